# vcan_tests/AgwVcanTest.cmake — register tests that need a vcan interface (CTest label `vcan`).
#
# Every such test runs through scripts/vcan-run: on the host's vcan0/vcan1 when the host kernel
# has vcan, else inside a user-mode Linux guest booted for that one test (~1-2 s on an idle
# machine; one vCPU). Include from any CMakeLists.txt:
#
#   include(${PROJECT_SOURCE_DIR}/vcan_tests/AgwVcanTest.cmake)
#   agw_add_vcan_gtest(agw_gateway_vcan_test SOURCES vcan_test.cpp LIBS agw_gateway)
#   agw_add_vcan_test(NAME my_e2e COMMAND $<TARGET_FILE:my_tool> --iface vcan0 TIMEOUT 120)
#   agw_add_vcan_pytest(NAME vcan_cyclic FILE ${PROJECT_SOURCE_DIR}/vcan_tests/test_cyclic.py)
#
# A plain add_test works too (what these helpers do, plus the properties below):
#   add_test(NAME x COMMAND ${AGW_VCAN_RUN} -- $<TARGET_FILE:x_test>)
#   set_tests_properties(x PROPERTIES LABELS vcan RUN_SERIAL TRUE TIMEOUT 660)
#
# Properties set: LABELS "vcan;<yours>", RUN_SERIAL (each test boots its own kernel on the
# shared cores and may take vcan0 down), TIMEOUT = vcan-run's --timeout + 60 s (so vcan-run
# reports the timeout itself and stops the guest), ENVIRONMENT AGW_BINARY_DIR and
# AGW_SOURCE_DIR. One CTest test per gtest executable: each test is one boot, so per-case
# discovery (gtest_discover_tests) would cost a boot per case.
include_guard(GLOBAL)

set(AGW_VCAN_RUN "${PROJECT_SOURCE_DIR}/scripts/vcan-run" CACHE INTERNAL "vcan test runner")
set(AGW_VCAN_PYTHON "/usr/bin/python3" CACHE FILEPATH
    "Python with Debian's python3-can and python3-pytest (not a pyenv one)")
set(AGW_VCAN_DEFAULT_TIMEOUT 600 CACHE STRING "Default per-test timeout of vcan tests (s)")

# agw_add_vcan_test(NAME n COMMAND cmd... [TIMEOUT s] [NICE n] [LABELS l...]
#                   [ENVIRONMENT k=v...] [WORKING_DIRECTORY d])
# NICE: vcan-run --nice (the guest's scheduling priority; for timing checks on a busy host).
function(agw_add_vcan_test)
  cmake_parse_arguments(V "" "NAME;TIMEOUT;WORKING_DIRECTORY;NICE" "COMMAND;LABELS;ENVIRONMENT"
                        ${ARGN})
  if(NOT V_NAME OR NOT V_COMMAND)
    message(FATAL_ERROR "agw_add_vcan_test: NAME and COMMAND are required")
  endif()
  if(NOT V_TIMEOUT)
    set(V_TIMEOUT ${AGW_VCAN_DEFAULT_TIMEOUT})
  endif()
  if(NOT V_WORKING_DIRECTORY)
    set(V_WORKING_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}")
  endif()
  math(EXPR ctest_timeout "${V_TIMEOUT} + 60")
  set(env "AGW_BINARY_DIR=${PROJECT_BINARY_DIR}" "AGW_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
      ${V_ENVIRONMENT})
  set(nice_args)
  if(NOT "${V_NICE}" STREQUAL "")
    set(nice_args --nice ${V_NICE})
  endif()
  add_test(NAME ${V_NAME} COMMAND ${AGW_VCAN_RUN} --timeout ${V_TIMEOUT} ${nice_args} -- ${V_COMMAND}
           WORKING_DIRECTORY "${V_WORKING_DIRECTORY}")
  set_tests_properties(${V_NAME} PROPERTIES
    LABELS "vcan;${V_LABELS}"
    RUN_SERIAL TRUE
    TIMEOUT ${ctest_timeout}
    ENVIRONMENT "${env}")
endfunction()

# agw_add_vcan_gtest(target SOURCES ... [LIBS ...] [TIMEOUT s] [LABELS ...] [ARGS ...])
# Builds a GoogleTest executable (gtest_main, agw_warnings, AGW_SOURCE_DIR/AGW_SHARED_DIR
# compile definitions, like agw_add_gtest) and registers it as one vcan test.
function(agw_add_vcan_gtest target)
  cmake_parse_arguments(G "" "TIMEOUT" "SOURCES;LIBS;LABELS;ARGS" ${ARGN})
  add_executable(${target} ${G_SOURCES})
  target_link_libraries(${target} PRIVATE agw_warnings GTest::gtest GTest::gtest_main ${G_LIBS})
  target_compile_definitions(${target} PRIVATE
    AGW_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    AGW_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
  set(timeout_args)
  if(G_TIMEOUT)
    set(timeout_args TIMEOUT ${G_TIMEOUT})
  endif()
  agw_add_vcan_test(NAME ${target} COMMAND $<TARGET_FILE:${target}> ${G_ARGS} ${timeout_args}
                    LABELS ${G_LABELS})
endfunction()

# agw_add_vcan_pytest(NAME n FILE test_x.py [TIMEOUT s] [NICE n] [LABELS ...] [ARGS ...])
# Runs one pytest file of vcan_tests/ (fixtures in conftest.py, helpers in vcan_harness.py)
# with Debian's Python; no bytecode or cache files are written to the source tree.
function(agw_add_vcan_pytest)
  cmake_parse_arguments(P "" "NAME;FILE;TIMEOUT;NICE" "LABELS;ARGS" ${ARGN})
  set(timeout_args)
  if(P_TIMEOUT)
    set(timeout_args TIMEOUT ${P_TIMEOUT})
  endif()
  if(NOT "${P_NICE}" STREQUAL "")
    list(APPEND timeout_args NICE ${P_NICE})
  endif()
  agw_add_vcan_test(NAME ${P_NAME}
    COMMAND ${AGW_VCAN_PYTHON} -m pytest -v -p no:cacheprovider -W ignore::DeprecationWarning
            ${P_ARGS} "${P_FILE}"
    ${timeout_args} LABELS ${P_LABELS} ENVIRONMENT PYTHONDONTWRITEBYTECODE=1)
endfunction()
