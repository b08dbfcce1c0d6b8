# tests/robust: fuzz targets (libFuzzer, in the sanitizer tree built with clang) and the instance
# lifecycle under valgrind (in the ordinary tree). tests/robust/README.md has the longer runs.
set(rt_dir ${KANEFMU_SOURCE_DIR}/tests/runtime)

if(KANEFMU_SANITIZE AND CMAKE_C_COMPILER_ID MATCHES "Clang")
  # the model reader, the formalism and the emitter, as kanefmu links them
  add_executable(fuzz_model_read fuzz_model_read.c)
  target_link_libraries(fuzz_model_read PRIVATE kf_fmu)
  target_link_options(fuzz_model_read PRIVATE -fsanitize=fuzzer)
  # fmi2DeSerializeFMUstate of the runtime with the hand-written pendulum
  add_executable(fuzz_fmu_state fuzz_fmu_state.c ${rt_dir}/model_pendulum.c)
  target_link_libraries(fuzz_fmu_state PRIVATE kf_runtime_static)
  target_link_options(fuzz_fmu_state PRIVATE -fsanitize=fuzzer)
  # short bounded runs in CI: a fixed number of inputs from the seeds, a fresh output corpus
  set(seeds ${CMAKE_CURRENT_SOURCE_DIR}/seeds)
  add_test(NAME fuzz_model_read_short
           COMMAND sh -c "rm -rf out_model && mkdir out_model && exec $<TARGET_FILE:fuzz_model_read> -runs=3000 -max_len=4096 -seed=1 -rss_limit_mb=2048 -timeout=20 out_model ${seeds}/model ${KANEFMU_SOURCE_DIR}/tests/cli/corpus"
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  add_test(NAME fuzz_fmu_state_short
           COMMAND sh -c "rm -rf out_state && mkdir out_state && exec $<TARGET_FILE:fuzz_fmu_state> -runs=20000 -seed=1 -timeout=20 out_state ${seeds}/state"
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(fuzz_model_read_short fuzz_fmu_state_short PROPERTIES TIMEOUT 300)
endif()

# the lifecycle: few cycles under valgrind here, 1000 by hand (README.md)
add_executable(lifecycle lifecycle.c)
target_compile_definitions(lifecycle PRIVATE RT_DLOPEN)
target_include_directories(lifecycle PRIVATE ${rt_dir} ${KANEFMU_SOURCE_DIR}/tests/unit
                                             ${KANEFMU_SOURCE_DIR}/fmi_headers)
target_link_libraries(lifecycle PRIVATE ${CMAKE_DL_LIBS} m)
add_dependencies(lifecycle kf_rt_fmu_pendulum)
find_program(VALGRIND valgrind)
if(VALGRIND AND NOT KANEFMU_SANITIZE)
  add_test(NAME lifecycle_valgrind
           COMMAND ${VALGRIND} --error-exitcode=99 --leak-check=full
                   --errors-for-leak-kinds=definite,indirect,possible --show-leak-kinds=all
                   $<TARGET_FILE:lifecycle> ${CMAKE_BINARY_DIR}/tests/runtime/fmu_pendulum.so
                   "{6b616e65-666d-7500-0000-70656e64756c}" 3)
  set_tests_properties(lifecycle_valgrind PROPERTIES TIMEOUT 300)
endif()
