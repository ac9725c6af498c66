# The Python module (python/) with pytest, against the module of this build tree.
if(TARGET _tddm)
  add_test(NAME python_module COMMAND ${TDDM_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/test_tddm.py)
  set_tests_properties(python_module PROPERTIES TIMEOUT 600 WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                       ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;TDDM_BINARY=$<TARGET_FILE:tddm>")
endif()
