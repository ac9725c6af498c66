tddm_add_test(test_capi SOURCES test_capi.cpp LIBS tddm_shared tddm_infer tddm_world)
# The installed package: cmake --install into a temporary prefix, examples/plan_c configured and built
# against it (not the build tree), run on a generated scene file. Not in a sanitizer build, whose
# library needs the sanitizer runtime that only its own executables carry.
if(NOT TDDM_SANITIZE AND NOT TDDM_FUZZ)
  add_test(NAME capi_installed_package COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_package.sh ${CMAKE_BINARY_DIR} $<TARGET_FILE:tddm>)
  set_tests_properties(capi_installed_package PROPERTIES TIMEOUT 600 WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
endif()
