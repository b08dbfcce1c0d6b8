cmake_minimum_required(VERSION 3.20)
project(kanefmu VERSION 0.1.0 LANGUAGES C)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(KANEFMU_WERROR "treat warnings as errors (on in CI)" OFF)
add_compile_options(-Wall -Wextra -Wpedantic)
if(KANEFMU_WERROR)
  add_compile_options(-Werror)
endif()

# the sanitizer tree of scripts/test.sh (build-asan/): AddressSanitizer and UndefinedBehaviorSanitizer
# on the tool, its libraries and the runtime's tests; with clang also the libFuzzer targets
option(KANEFMU_SANITIZE "build with -fsanitize=address,undefined" OFF)
if(KANEFMU_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  if(CMAKE_C_COMPILER_ID MATCHES "Clang")
    # coverage for the fuzz targets of tests/robust (linked with -fsanitize=fuzzer there)
    add_compile_options(-fsanitize=fuzzer-no-link)
  endif()
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(PkgConfig REQUIRED)
find_package(LibXml2 REQUIRED)
find_package(ZLIB REQUIRED)
pkg_check_modules(MINIZIP REQUIRED IMPORTED_TARGET minizip)

# where the FMU build step finds the runtime and the static SUNDIALS libraries
set(KANEFMU_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR})

add_subdirectory(src)
add_subdirectory(packaging)
option(KANEFMU_TESTS "build the tests" ON)
if(KANEFMU_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
