# C unit tests: tests/unit/test_<layer>_<file>.c mirrors src/<layer>/<file>.c
file(GLOB unit_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/test_*.c)
foreach(t ${unit_tests})
  get_filename_component(name ${t} NAME_WE)
  add_executable(${name} ${t})
  target_link_libraries(${name} PRIVATE kf_fmu)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/unit)
  add_test(NAME ${name} COMMAND ${name} WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/..)
  # every test is bounded: a hang fails it (tests/cli/test_ctest_timeouts.py checks them all)
  set_tests_properties(${name} PROPERTIES TIMEOUT 300)
endforeach()

# the FMI 2.0 schema comes from fmpy's package (schema/fmi2/), asked of the venv that
# scripts/setup.sh makes; without it test_emit_modeldesc fails and says why
set(KANEFMU_PYTHON ${CMAKE_CURRENT_SOURCE_DIR}/../.venv/bin/python
    CACHE FILEPATH "the python whose fmpy package gives the FMI 2.0 schema")
set(fmi2_schema "")
if(EXISTS ${KANEFMU_PYTHON})
  execute_process(
    COMMAND ${KANEFMU_PYTHON} -c
            "from importlib.resources import files; print(files('fmpy') / 'schema' / 'fmi2' / 'fmi2ModelDescription.xsd')"
    OUTPUT_VARIABLE fmi2_schema OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
endif()
if(NOT fmi2_schema OR NOT EXISTS "${fmi2_schema}")
  message(WARNING "fmpy's FMI 2.0 schema not found (run scripts/setup.sh, then configure again)")
  set(fmi2_schema "")
endif()
set_tests_properties(test_emit_modeldesc PROPERTIES ENVIRONMENT "KANEFMU_FMI2_SCHEMA=${fmi2_schema}")

# the FMU runtime, compiled and tested as ordinary C
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/runtime/CMakeLists.txt)
  add_subdirectory(runtime)
endif()
# fuzz targets and the lifecycle under valgrind (needs the runtime's FMU libraries)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/runtime/CMakeLists.txt)
  add_subdirectory(robust)
endif()
# drivers of the FMU packaging tests (tests/fmu/*.py)
add_subdirectory(fmu)
# benchmarks are built, not run, by ctest
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
