# One harness per reader of outside bytes. Every harness is built twice where it can be:
#  - fuzz_replay_NAME (any compiler, always): runs the committed seeds (tests/fuzz/corpus/NAME) and
#    every input a fuzzer once found (tests/fuzz/regressions/NAME) as the CTest test fuzz_replay_NAME;
#  - fuzz_NAME (clang, -DTDDM_FUZZ=ON): the libFuzzer executable that tools/fuzz.sh NAME SECONDS runs.
set(TDDM_FUZZERS safetensors scenes scenarios anchors checkpoint config model_folder)
set(TDDM_FUZZ_LIBS_safetensors tddm_nn)
set(TDDM_FUZZ_LIBS_scenes tddm_data)
set(TDDM_FUZZ_LIBS_scenarios tddm_data)
set(TDDM_FUZZ_LIBS_anchors tddm_data)
set(TDDM_FUZZ_LIBS_checkpoint tddm_train)
set(TDDM_FUZZ_LIBS_config tddm_train)
set(TDDM_FUZZ_LIBS_model_folder tddm_infer)

foreach(name ${TDDM_FUZZERS})
  add_executable(fuzz_replay_${name} fuzz_${name}.cpp replay_main.cpp)
  target_link_libraries(fuzz_replay_${name} PRIVATE ${TDDM_FUZZ_LIBS_${name}})
  target_include_directories(fuzz_replay_${name} PRIVATE ${CMAKE_SOURCE_DIR})
  target_compile_definitions(fuzz_replay_${name} PRIVATE TDDM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_test(NAME fuzz_replay_${name} COMMAND fuzz_replay_${name} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}
           ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name} WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  if(TDDM_FUZZ)
    add_executable(fuzz_${name} fuzz_${name}.cpp)
    target_link_libraries(fuzz_${name} PRIVATE ${TDDM_FUZZ_LIBS_${name}})
    target_include_directories(fuzz_${name} PRIVATE ${CMAKE_SOURCE_DIR})
    target_compile_definitions(fuzz_${name} PRIVATE TDDM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  endif()
endforeach()

# The Python converters' fuzzer (tools/fuzz_converters.py) replays its seeds and kept findings too.
foreach(name convert_npz convert_scenarionet)
  add_test(NAME fuzz_replay_${name} COMMAND ${TDDM_PYTHON} ${CMAKE_SOURCE_DIR}/tools/fuzz_converters.py ${name} --replay
           ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name}
           WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
endforeach()

# Writes the seed files that need the project's own writers (tiny weights, a checkpoint, anchors, a
# model folder's config and stats): fuzz_make_seeds tests/fuzz/corpus. The scene, scenario and config
# seeds are files of tddm generate / tddm scenes and configs/ (docs/reliability.md says how).
add_executable(fuzz_make_seeds make_seeds.cpp)
target_link_libraries(fuzz_make_seeds PRIVATE tddm_infer tddm_train)
target_include_directories(fuzz_make_seeds PRIVATE ${CMAKE_SOURCE_DIR})
