# tests/runtime: the FMU runtime in templates/, built and tested as ordinary C.
#
# Included by tests/CMakeLists.txt, or configured by itself while the rest of the tree is
# still growing:  cmake -S tests/runtime -B build-rt && cmake --build build-rt && ctest ...
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  cmake_minimum_required(VERSION 3.20)
  project(kanefmu_runtime LANGUAGES C)
  set(CMAKE_C_STANDARD 11)
  set(CMAKE_C_STANDARD_REQUIRED ON)
  set(CMAKE_C_EXTENSIONS OFF)
  if(NOT CMAKE_BUILD_TYPE)
    set(CMAKE_BUILD_TYPE RelWithDebInfo)
  endif()
  option(KANEFMU_WERROR "treat warnings as errors" ON)
  add_compile_options(-Wall -Wextra -Wpedantic)
  if(KANEFMU_WERROR)
    add_compile_options(-Werror)
  endif()
  get_filename_component(KANEFMU_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)
  enable_testing()
endif()

include(${KANEFMU_SOURCE_DIR}/templates/kf_fmu_build.cmake)
find_package(Threads REQUIRED)

set(rt_dir ${CMAKE_CURRENT_SOURCE_DIR})
set(rt_fmu_cflags -Wall -Wextra -Wpedantic)
if(KANEFMU_WERROR)
  list(APPEND rt_fmu_cflags -Werror)
endif()

# the test models as FMU libraries, made by the recipe exactly as kanefmu makes an FMU; for the
# benchmark also with Co-Simulation steps past the communication points (kf_rt_cs.c)
foreach(model pendulum oscillator null)
  kf_add_fmu_library(kf_rt_fmu_${model} MODEL ${rt_dir}/model_${model}.c
                     OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/fmu_${model}.so CFLAGS ${rt_fmu_cflags})
endforeach()
foreach(model pendulum null)
  kf_add_fmu_library(kf_rt_fmu_${model}_past MODEL ${rt_dir}/model_${model}.c
                     OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/fmu_${model}_past.so
                     CFLAGS ${rt_fmu_cflags} -DKF_CS_STEP_PAST=1)
endforeach()

# the runtime as a static library, for tests that link it with one model: with every
# Co-Simulation step landing exactly on its end (KF_CS_STEP_PAST=0), and as FMUs have it
# (KF_CS_STEP_PAST=1: CVODE may step past communication points while nothing is set, kf_rt_cs.c)
kf_fmu_runtime_sources(rt_sources)
foreach(lib kf_runtime_static kf_runtime_static_past)
  add_library(${lib} STATIC ${rt_sources})
  target_include_directories(${lib} PUBLIC ${KF_TEMPLATES_DIR} ${KF_FMI_HEADERS}
                                           ${KF_SUNDIALS_INCLUDE})
  target_link_libraries(${lib} PUBLIC
    ${KF_SUNDIALS_LIBDIR}/libsundials_arkode.a ${KF_SUNDIALS_LIBDIR}/libsundials_cvode.a
    ${KF_SUNDIALS_LIBDIR}/libsundials_nvecserial.a
    ${KF_SUNDIALS_LIBDIR}/libsundials_sunmatrixdense.a
    ${KF_SUNDIALS_LIBDIR}/libsundials_sunlinsoldense.a m)
endforeach()
target_compile_definitions(kf_runtime_static PUBLIC KF_CS_STEP_PAST=0)
target_compile_definitions(kf_runtime_static_past PUBLIC KF_CS_STEP_PAST=1)

# test_rt_<name>.c linked with the runtime and model_<model>.c; with PAST also as
# test_rt_<name>_past against the runtime that steps past communication points
function(kf_rt_test name model)
  cmake_parse_arguments(PARSE_ARGV 2 A "PAST" "" "")
  set(variants test_rt_${name}:kf_runtime_static)
  if(A_PAST)
    list(APPEND variants test_rt_${name}_past:kf_runtime_static_past)
  endif()
  foreach(v IN LISTS variants)
    string(REPLACE ":" ";" v "${v}")
    list(GET v 0 exe)
    list(GET v 1 lib)
    add_executable(${exe} ${rt_dir}/test_rt_${name}.c ${rt_dir}/model_${model}.c)
    target_compile_definitions(${exe} PRIVATE RT_LINKED)
    target_include_directories(${exe} PRIVATE ${rt_dir} ${KANEFMU_SOURCE_DIR}/tests/unit)
    target_link_libraries(${exe} PRIVATE ${lib} Threads::Threads)
    add_test(NAME ${exe} COMMAND ${exe})
    set_tests_properties(${exe} PROPERTIES TIMEOUT 300)
  endforeach()
endfunction()

kf_rt_test(cs oscillator PAST)
# the oscillator without its event indicator: steps with new inputs then go to the runtime's own
# Runge-Kutta loop instead of ARKODE's (kf_rt_cs.c)
add_executable(test_rt_cs_noevents ${rt_dir}/test_rt_cs.c ${rt_dir}/model_oscillator.c)
target_compile_definitions(test_rt_cs_noevents PRIVATE RT_LINKED KF_OSC_NO_EVENTS)
target_include_directories(test_rt_cs_noevents PRIVATE ${rt_dir} ${KANEFMU_SOURCE_DIR}/tests/unit)
target_link_libraries(test_rt_cs_noevents PRIVATE kf_runtime_static_past Threads::Threads)
add_test(NAME test_rt_cs_noevents COMMAND test_rt_cs_noevents)
set_tests_properties(test_rt_cs_noevents PROPERTIES TIMEOUT 300)
kf_rt_test(me pendulum)
kf_rt_test(api pendulum)
kf_rt_test(state pendulum PAST)
kf_rt_test(dirder pendulum)
kf_rt_test(threads pendulum PAST)
kf_rt_test(failures pendulum PAST)
kf_rt_test(events oscillator PAST)
kf_rt_test(state_values pendulum)
# a step whose work is not bounded never returns: fail instead of hanging
set_tests_properties(test_rt_failures test_rt_failures_past test_rt_state_values
                     PROPERTIES TIMEOUT 120)

# the FMU libraries themselves: loaded with dlopen, and their symbol tables checked
add_executable(test_rt_dlopen ${rt_dir}/test_rt_dlopen.c)
target_compile_definitions(test_rt_dlopen PRIVATE RT_DLOPEN)
target_include_directories(test_rt_dlopen PRIVATE ${rt_dir} ${KANEFMU_SOURCE_DIR}/tests/unit
                                                  ${KF_FMI_HEADERS})
target_link_libraries(test_rt_dlopen PRIVATE ${CMAKE_DL_LIBS} m)
add_dependencies(test_rt_dlopen kf_rt_fmu_pendulum kf_rt_fmu_oscillator)
add_test(NAME test_rt_dlopen
         COMMAND test_rt_dlopen ${CMAKE_CURRENT_BINARY_DIR}/fmu_pendulum.so
                 ${CMAKE_CURRENT_BINARY_DIR}/fmu_oscillator.so)

add_test(NAME test_rt_exports
         COMMAND sh ${rt_dir}/check_exports.sh ${CMAKE_CURRENT_BINARY_DIR}/fmu_pendulum.so
                 ${CMAKE_CURRENT_BINARY_DIR}/fmu_oscillator.so
                 ${CMAKE_CURRENT_BINARY_DIR}/fmu_null.so)
set_tests_properties(test_rt_dlopen test_rt_exports PROPERTIES TIMEOUT 300)

# benchmark: built, never run by ctest; `bench_dostep fmu_null_past.so fmu_pendulum_past.so`
# measures the runtime that steps past communication points
add_executable(bench_dostep ${KANEFMU_SOURCE_DIR}/tests/bench/bench_dostep.c)
target_compile_definitions(bench_dostep PRIVATE RT_DLOPEN
  BENCH_NULL_FMU="${CMAKE_CURRENT_BINARY_DIR}/fmu_null.so"
  BENCH_PENDULUM_FMU="${CMAKE_CURRENT_BINARY_DIR}/fmu_pendulum.so")
target_include_directories(bench_dostep PRIVATE ${rt_dir} ${KANEFMU_SOURCE_DIR}/tests/unit
                                                ${KF_FMI_HEADERS})
target_link_libraries(bench_dostep PRIVATE ${CMAKE_DL_LIBS} m)
add_dependencies(bench_dostep kf_rt_fmu_null kf_rt_fmu_pendulum kf_rt_fmu_null_past
                 kf_rt_fmu_pendulum_past)
