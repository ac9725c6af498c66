add_library(tddm_util STATIC h5.cpp h5_chunks.cpp h5_headers.cpp chunk_codec.cpp config.cpp files.cpp memory.cpp progress.cpp threads.cpp loop_pool.cpp)
target_include_directories(tddm_util PUBLIC ${CMAKE_SOURCE_DIR})
target_include_directories(tddm_util SYSTEM PUBLIC ${HDF5_INCLUDE_DIRS})
target_link_libraries(tddm_util PUBLIC ${HDF5_C_LIBRARIES} nlohmann_json::nlohmann_json Eigen3::Eigen OpenMP::OpenMP_CXX)
find_package(ZLIB REQUIRED)  # chunk_codec.cpp: HDF5's deflate filter, undone here (h5_chunks.h)
target_link_libraries(tddm_util PRIVATE ZLIB::ZLIB)

# The process group (util/dist.h): MPI when the build has it, one process otherwise. Its own library so
# that only the code that distributes work links MPI.
add_library(tddm_dist STATIC dist.cpp)
target_link_libraries(tddm_dist PUBLIC tddm_util)
if(TDDM_WITH_MPI)
  target_compile_definitions(tddm_dist PRIVATE TDDM_WITH_MPI)
  target_link_libraries(tddm_dist PRIVATE MPI::MPI_C)
endif()
