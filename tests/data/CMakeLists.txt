tddm_add_test(test_geometry SOURCES test_geometry.cpp LIBS tddm_data)
tddm_add_test(test_scenario_io SOURCES test_scenario_io.cpp LIBS tddm_data)
tddm_add_test(test_features SOURCES test_features.cpp LIBS tddm_data)
tddm_add_test(test_scene_dataset SOURCES test_scene_dataset.cpp LIBS tddm_data)
tddm_add_test(test_stats SOURCES test_stats.cpp LIBS tddm_data)
tddm_add_test(test_augment SOURCES test_augment.cpp LIBS tddm_data)
tddm_add_test(test_loader SOURCES test_loader.cpp LIBS tddm_data)

# The Python converters (numpy + h5py from the project venv; exit 77 = skipped).
set(TDDM_REALDATA "${CMAKE_SOURCE_DIR}/../shared/realdata/scenarionet")
add_test(NAME convert_npz COMMAND ${TDDM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_convert_npz.py --tddm $<TARGET_FILE:tddm>)
add_test(NAME convert_scenarionet_real COMMAND ${TDDM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_convert_scenarionet.py
         --tddm $<TARGET_FILE:tddm> --realdata ${TDDM_REALDATA})
add_test(NAME convert_scenarionet_bad_input COMMAND ${TDDM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_convert_scenarionet.py
         --tddm $<TARGET_FILE:tddm> --bad-input)
set_tests_properties(convert_npz convert_scenarionet_real convert_scenarionet_bad_input PROPERTIES
                     SKIP_RETURN_CODE 77 WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})

# k-means anchors (engine engineer's part of the data issue)
tddm_add_test(test_anchors SOURCES test_anchors.cpp LIBS tddm_data)
add_test(NAME kmeans_vs_sklearn COMMAND ${TDDM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/kmeans_check.py --tddm $<TARGET_FILE:tddm>)
set_tests_properties(kmeans_vs_sklearn PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
