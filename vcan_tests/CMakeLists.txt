# vcan_tests/ — end-to-end tests on a real vcan interface (CTest label `vcan`), each run through
# scripts/vcan-run (host vcan, or a user-mode Linux guest). See DESIGN.md.
include(${PROJECT_SOURCE_DIR}/vcan_tests/AgwVcanTest.cmake)

# The runner itself, from the host side: exit status, stdout/stderr, cwd/env, timeout, nesting.
add_test(NAME vcan_run_selftest
         COMMAND ${AGW_VCAN_PYTHON} -m pytest -v -p no:cacheprovider -W ignore::DeprecationWarning
                 ${CMAKE_CURRENT_SOURCE_DIR}/test_vcan_run.py
         WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(vcan_run_selftest PROPERTIES LABELS vcan RUN_SERIAL TRUE TIMEOUT 600
  ENVIRONMENT "AGW_BINARY_DIR=${PROJECT_BINARY_DIR};PYTHONDONTWRITEBYTECODE=1")

# The whole chain: cansend -> candump -L -> python-can (and back), kernel timestamps.
agw_add_vcan_pytest(NAME vcan_smoke FILE ${CMAKE_CURRENT_SOURCE_DIR}/test_smoke.py TIMEOUT 300)

# A gtest executable from the build tree inside the guest, registered the plain way
# (what agw_add_vcan_gtest does): its exit status is the test's result.
add_executable(agw_vcan_socketcan_test socketcan_test.cpp)
target_link_libraries(agw_vcan_socketcan_test PRIVATE agw_warnings GTest::gtest GTest::gtest_main)
add_test(NAME agw_vcan_socketcan_test
         COMMAND ${PROJECT_SOURCE_DIR}/scripts/vcan-run -- $<TARGET_FILE:agw_vcan_socketcan_test>)
set_tests_properties(agw_vcan_socketcan_test PROPERTIES LABELS vcan RUN_SERIAL TRUE TIMEOUT 600)

# Tools for the tests and for vcan_tests/tools/measure_facts.py.
add_executable(agw_vcan_periodic_sender tools/periodic_sender.cpp)
target_link_libraries(agw_vcan_periodic_sender PRIVATE agw_warnings CLI11::CLI11 fmt::fmt)
# The benchmark's receiver: kernel timestamps of every frame, no I/O while receiving.
add_executable(agw_vcan_rx_stamps tools/rx_stamps.cpp)
target_link_libraries(agw_vcan_rx_stamps PRIVATE agw_warnings)
# Counts a program's system calls at full speed (LD_PRELOAD): the work-per-tick check and the
# benchmark (strace in the guest slows the program under test too much to keep its pattern).
enable_language(C)
add_library(agw_vcan_syscall_count MODULE tools/syscall_count.c)
target_compile_options(agw_vcan_syscall_count PRIVATE -Wall -Wextra
                       $<$<BOOL:${AGW_WERROR}>:-Werror>)
target_link_libraries(agw_vcan_syscall_count PRIVATE ${CMAKE_DL_LIBS})
# Sends a frame and SIGKILLs a process a given time later (test_kill_save.py).
add_executable(agw_vcan_kill_after_send tools/kill_after_send.cpp)
target_link_libraries(agw_vcan_kill_after_send PRIVATE agw_warnings)
# CLI11's headers trip g++ 12's -Wnull-dereference (a false positive inside std::string).
set_source_files_properties(tools/periodic_sender.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)

# The end-to-end suite: the real angle-gateway on vcan0, judged over CAN only.
# --nice -19 raises the guest's scheduling priority on a busy host (needs CAP_SYS_NICE; without
# it vcan-run says so and runs anyway): the timing checks judge the gateway, not the neighbours.
set(AGW_VCAN_E2E_NICE "-19" CACHE STRING "vcan-run --nice for the end-to-end tests ('' = none)")
set(e2e_pytest_args -rA)
foreach(t cyclic calibration refusals faults)
  agw_add_vcan_pytest(NAME vcan_e2e_${t} FILE ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.py
                      TIMEOUT 600 NICE "${AGW_VCAN_E2E_NICE}" ARGS ${e2e_pytest_args})
endforeach()
# 100 gateway starts, each killed during a SAVE (a few minutes in a UML guest).
agw_add_vcan_pytest(NAME vcan_e2e_kill_save FILE ${CMAKE_CURRENT_SOURCE_DIR}/test_kill_save.py
                    TIMEOUT 1200 ARGS ${e2e_pytest_args})

# angle-gateway-ctl against the real gateway (status, calibrate + SAVE, lock-out, no gateway).
agw_add_vcan_pytest(NAME vcan_e2e_ctl FILE ${CMAKE_CURRENT_SOURCE_DIR}/test_ctl.py
                    TIMEOUT 600 NICE "${AGW_VCAN_E2E_NICE}" ARGS ${e2e_pytest_args})
# status --watch as an E2E receiver: AngleData at 1 kHz from the gateway, injected faulty frames.
agw_add_vcan_pytest(NAME vcan_e2e_ctl_watch FILE ${CMAKE_CURRENT_SOURCE_DIR}/test_ctl_watch.py
                    TIMEOUT 600 NICE "${AGW_VCAN_E2E_NICE}" ARGS ${e2e_pytest_args})
