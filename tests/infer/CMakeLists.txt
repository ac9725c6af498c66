tddm_add_test(test_sampler SOURCES test_sampler.cpp LIBS tddm_infer)
add_test(NAME pytorch_roundtrip COMMAND ${TDDM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_roundtrip.py $<TARGET_FILE:tddm>)
set_tests_properties(pytorch_roundtrip PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
tddm_add_test(test_shipped_model SOURCES test_shipped_model.cpp LIBS tddm_infer tddm_world)
