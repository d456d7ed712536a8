cmake_minimum_required(VERSION 3.25)
project(angle_gateway VERSION 0.1.0 DESCRIPTION "CAN-bus angle encoder gateway for TMAG6180/6181"
        LANGUAGES CXX)

# ---------------------------------------------------------------------------
# Options
option(AGW_WERROR "Treat warnings as errors (CI turns this on)" OFF)
option(AGW_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(AGW_BUILD_BENCHMARKS "Build the Google Benchmark executables" ON)
option(AGW_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)
option(AGW_VCAN_TESTS "Register the end-to-end vcan tests with CTest" ON)

set(CMAKE_CXX_STANDARD 23)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

# ---------------------------------------------------------------------------
# Dependencies: Debian packages only (see README "Dependencies").
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(kissfft CONFIG REQUIRED COMPONENTS SHARED float)
find_package(fmt REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(GPIOD REQUIRED IMPORTED_TARGET libgpiod)
find_package(GTest REQUIRED)
if(AGW_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

# ---------------------------------------------------------------------------
# Project-wide compile settings, applied through an interface target so that
# third-party code is not affected.
add_library(agw_warnings INTERFACE)
target_compile_options(agw_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Woverloaded-virtual
  -Wimplicit-fallthrough -Wformat=2 -Wnull-dereference -Wcast-qual
  $<$<BOOL:${AGW_WERROR}>:-Werror>)
target_include_directories(agw_warnings INTERFACE ${PROJECT_SOURCE_DIR})
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  # GCC 12 at -O3 (Release) reports -Wrestrict inside libstdc++'s std::string operator+ and
  # insert (GCC bug 105329, fixed in 13): a false positive in library code, not ours.
  target_compile_options(agw_warnings INTERFACE -Wno-restrict)
endif()

if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  # Clang is used for the libFuzzer build only (scripts/fuzz). libstdc++ 12's <expected> is gated
  # on __cpp_concepts >= 202002L (P0848, conditionally trivial special members), which clang 16
  # implements but does not advertise yet; clang < 16 lacks the feature.
  if(CMAKE_CXX_COMPILER_VERSION VERSION_LESS 16)
    message(FATAL_ERROR "clang ${CMAKE_CXX_COMPILER_VERSION} cannot compile libstdc++'s "
                        "<expected>; use clang++-16 (Debian clang-16)")
  endif()
  add_compile_options(-D__cpp_concepts=202002L -Wno-macro-redefined)
endif()

if(AGW_SANITIZE)
  # -O1 -g1 after the build type's -O2 -g: the sanitizer build is there to find memory errors and
  # undefined behaviour, and -O1 is what ASan recommends; line tables are all its stack traces
  # need. It compiles about 3x faster (protocol/tests/codec_test.cpp: 86 s against 249 s with
  # -O2 -g, the same machine interleaved), which is most of the CI's sanitizer step.
  add_compile_options(-O1 -g1 -fsanitize=address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

enable_testing()
include(GoogleTest)

# The layout rules the compiler cannot see, since the repository root is on every include path:
# nothing outside a module includes its src/ (white-box *_internal_test files excepted), no .cpp
# beside the public headers, the target names of CONTRIBUTING.md (scripts/check-layout).
add_test(NAME check_layout COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-layout ${PROJECT_SOURCE_DIR})
set_tests_properties(check_layout PROPERTIES LABELS unit TIMEOUT 60)

# agw_add_gtest(NAME SOURCES... LIBS ...) — one GoogleTest executable, tests discovered by CTest.
function(agw_add_gtest name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE agw_warnings GTest::gtest GTest::gtest_main ${T_LIBS})
  target_compile_definitions(${name} PRIVATE
    AGW_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    AGW_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS unit ENVIRONMENT "AGW_BINARY_DIR=${PROJECT_BINARY_DIR}")
  # CMake 3.25's gtest_discover_tests splits list-valued PROPERTIES, so extra labels are set by
  # a script CTest includes after the discovered tests (it defines ${name}_TESTS).
  if(T_LABELS)
    string(JOIN ";" label_list unit ${T_LABELS})
    set(label_file "${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake")
    file(WRITE "${label_file}" "foreach(test_name IN LISTS ${name}_TESTS)\n"
      "  set_tests_properties(\"\${test_name}\" PROPERTIES LABELS \"${label_list}\")\n"
      "endforeach()\n")
    set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${label_file}")
  endif()
endfunction()

# The allocation counter of the no-allocation tests: link it (LIBS agw_test_counting_new) into a
# test binary of its own, it replaces the global operator new of that binary.
add_library(agw_test_counting_new OBJECT calib/tests/counting_new.cpp)
target_link_libraries(agw_test_counting_new PRIVATE agw_warnings)

# agw_add_benchmark(NAME SOURCES... LIBS ...) — a Google Benchmark executable, plus a smoke test.
function(agw_add_benchmark name)
  if(NOT AGW_BUILD_BENCHMARKS)
    return()
  endif()
  cmake_parse_arguments(B "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${B_SOURCES})
  target_link_libraries(${name} PRIVATE agw_warnings benchmark::benchmark ${B_LIBS})
  set_property(GLOBAL APPEND PROPERTY AGW_BENCHMARKS ${name})
  # Smoke run (every case once, briefly): a benchmark that no longer runs fails the tests.
  # Figures come from running the executable itself, never from this test.
  add_test(NAME ${name}_smoke COMMAND ${name} --benchmark_min_time=0.001)
  set_tests_properties(${name}_smoke PROPERTIES LABELS "bench" TIMEOUT 300)
endfunction()

add_subdirectory(common)  # clock read, whole-file read, atomic file write
add_subdirectory(calib)
add_subdirectory(protocol)
add_subdirectory(gateway)
if(AGW_VCAN_TESTS)
  add_subdirectory(vcan_tests)
endif()
