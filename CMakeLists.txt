cmake_minimum_required(VERSION 3.25)
project(tddm VERSION 0.9.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# Position-independent code everywhere: the static libraries also go into libtddm.so (capi/).
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
include(GNUInstallDirs)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# No fast-math anywhere: it breaks erf/tanh GELU and NaN checks.
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -march=native -DNDEBUG")
set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O2 -g -march=native -DNDEBUG")
add_compile_options(-Wall -Wextra -Wno-unused-parameter)
# Eigen never starts threads of its own: every parallel loop is the kernels' parallel_for
# (autograd/kernels.h on util/loop_pool.h), which does not nest and does not stall under load.
add_compile_definitions(EIGEN_DONT_PARALLELIZE)
# AddressSanitizer + UndefinedBehaviorSanitizer (tools/test.sh builds the suite this way in
# build-san with clang): any finding ends the test that made it.
option(TDDM_SANITIZE "build with -fsanitize=address,undefined" OFF)
if(TDDM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# libFuzzer harnesses (tests/fuzz, tools/fuzz.sh): clang only; every library gets the coverage
# instrumentation (fuzzer-no-link), the harnesses link libFuzzer. Usually with TDDM_SANITIZE in the
# same clang build folder (build-san), which then serves the sanitized suite and the fuzzers alike.
option(TDDM_FUZZ "build the libFuzzer harnesses of tests/fuzz (clang)" OFF)
if(TDDM_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "TDDM_FUZZ needs clang (CC=clang CXX=clang++), not ${CMAKE_CXX_COMPILER_ID}")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
if(NOT SKBUILD)  # pip install . builds the Python module only (pyproject.toml)
  find_package(GTest REQUIRED)
endif()
find_package(Threads REQUIRED)
# MPI (OpenMPI from Debian, installed by tools/setup.sh): data-parallel training and sharded evaluation
# across processes (docs/distributed.md). Optional: without it every collective is the one-process case.
option(TDDM_MPI "build with MPI when it is found" ON)
set(TDDM_WITH_MPI OFF)
if(TDDM_MPI)
  find_package(MPI COMPONENTS C)
  if(MPI_C_FOUND)
    set(TDDM_WITH_MPI ON)
  endif()
endif()
message(STATUS "tddm: MPI ${TDDM_WITH_MPI}")
# GEMMs of linear layers on Debian's OpenBLAS (libopenblas-pthread-dev, installed by tools/setup.sh):
# 1.2-1.4x Eigen's speed at the model's shapes on AVX2 (docs/performance.md). It is run with one
# thread per call on fixed tiles (autograd/gemm.cpp), which keeps the bits independent of the thread
# count. The pthread build, not the serial one: the serial build shares its packing buffers between
# concurrent callers without a lock (Trainer.SameBitsWithOneAndTwoThreads caught it).
# Without it (or with -DTDDM_OPENBLAS=OFF) every GEMM is Eigen's.
option(TDDM_OPENBLAS "GEMMs on OpenBLAS when it is found" ON)
set(TDDM_WITH_OPENBLAS OFF)
if(TDDM_OPENBLAS)
  find_library(TDDM_OPENBLAS_PTHREAD_LIBRARY openblas PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/openblas-pthread NO_DEFAULT_PATH)
  find_path(TDDM_OPENBLAS_PTHREAD_INCLUDE cblas.h PATHS /usr/include/${CMAKE_LIBRARY_ARCHITECTURE}/openblas-pthread NO_DEFAULT_PATH)
  if(TDDM_OPENBLAS_PTHREAD_LIBRARY AND TDDM_OPENBLAS_PTHREAD_INCLUDE)
    set(TDDM_WITH_OPENBLAS ON)
  endif()
endif()
message(STATUS "tddm: OpenBLAS GEMMs ${TDDM_WITH_OPENBLAS}")

enable_testing()
include(GoogleTest)

# Python interpreter used by the tooling tests (the project venv made by tools/setup.sh).
set(TDDM_PYTHON "${CMAKE_SOURCE_DIR}/.venv/bin/python" CACHE FILEPATH "Python for tooling tests")

add_subdirectory(util)
add_subdirectory(autograd)
add_subdirectory(nn)
add_subdirectory(data)
add_subdirectory(sim)
add_subdirectory(world)
add_subdirectory(train)
add_subdirectory(infer)
add_subdirectory(sweep)
add_subdirectory(bench)
add_subdirectory(cli)
add_subdirectory(capi)
# The Python module (python/): pybind11 from the project venv (tools/setup.sh) or, under pip, from the
# build environment. Without pybind11 the rest builds and the Python tests skip.
option(TDDM_PYTHON_MODULE "build the Python module tddm._tddm when pybind11 is found" ON)
if(TDDM_PYTHON_MODULE)
  if(NOT Python_EXECUTABLE AND EXISTS ${TDDM_PYTHON})
    set(Python_EXECUTABLE ${TDDM_PYTHON})
  endif()
  find_package(Python 3.9 COMPONENTS Interpreter Development.Module)
  if(Python_FOUND AND NOT pybind11_DIR)
    execute_process(COMMAND ${Python_EXECUTABLE} -m pybind11 --cmakedir OUTPUT_VARIABLE TDDM_PYBIND11_DIR
                    OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
    if(TDDM_PYBIND11_DIR)
      set(pybind11_DIR ${TDDM_PYBIND11_DIR})
    endif()
  endif()
  find_package(pybind11 CONFIG QUIET)
  if(Python_FOUND AND pybind11_FOUND)
    add_subdirectory(python)
  else()
    message(STATUS "tddm: no pybind11 or Python headers: the Python module is not built")
  endif()
endif()
if(NOT SKBUILD)
  add_subdirectory(tests)
endif()
