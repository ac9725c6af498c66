add_library(tddm_autograd STATIC
  gemm.cpp
  ops_linear.cpp
  ops_elementwise.cpp
  ops_reduce.cpp
  ops_shape.cpp
  ops_norm.cpp
  ops_attention.cpp
  ops_loss.cpp
  ops_features.cpp
)
target_link_libraries(tddm_autograd PUBLIC tddm_util Eigen3::Eigen OpenMP::OpenMP_CXX)
if(TDDM_WITH_OPENBLAS)
  target_compile_definitions(tddm_autograd PRIVATE TDDM_WITH_OPENBLAS)
  target_include_directories(tddm_autograd PRIVATE ${TDDM_OPENBLAS_PTHREAD_INCLUDE})
  target_link_libraries(tddm_autograd PUBLIC ${TDDM_OPENBLAS_PTHREAD_LIBRARY})
endif()
