# The Python module tddm._tddm (pybind11 on the engine's static libraries). In this build tree it lands
# in build/python/tddm beside a copy of python/tddm/__init__.py, which the tests import; `pip install .`
# (scikit-build-core, pyproject.toml) builds only this target and installs the package.
pybind11_add_module(_tddm bindings.cpp)
target_link_libraries(_tddm PRIVATE tddm_infer tddm_sim tddm_data tddm_nn tddm_autograd tddm_util)
set_target_properties(_tddm PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/tddm)
add_custom_command(TARGET _tddm POST_BUILD
                   COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/tddm/__init__.py
                           ${CMAKE_BINARY_DIR}/python/tddm/__init__.py)
install(TARGETS _tddm LIBRARY DESTINATION tddm COMPONENT python)
install(FILES tddm/__init__.py DESTINATION tddm COMPONENT python)
