add_library(tddm_util STATIC h5.cpp config.cpp files.cpp memory.cpp progress.cpp threads.cpp)
target_include_directories(tddm_util PUBLIC ${CMAKE_SOURCE_DIR})
target_include_directories(tddm_util SYSTEM PUBLIC ${HDF5_INCLUDE_DIRS})
target_link_libraries(tddm_util PUBLIC ${HDF5_C_LIBRARIES} nlohmann_json::nlohmann_json Eigen3::Eigen OpenMP::OpenMP_CXX)
