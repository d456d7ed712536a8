# gateway/can — SocketCAN for the gateway: CanSocket, InterfaceMonitor, error frames, CanProbe
# (see DESIGN.md).
add_library(agw_gateway_can STATIC
  src/status.cpp
  src/can_error.cpp
  src/socketcan_abi.cpp
  src/can_socket.cpp
  src/interface_monitor.cpp
  src/can_probe.cpp)
target_link_libraries(agw_gateway_can PUBLIC agw_warnings fmt::fmt)

# Host tests: everything that does not need AF_CAN.
agw_add_gtest(agw_gateway_can_test
  SOURCES tests/can_error_test.cpp tests/socketcan_abi_test.cpp tests/can_socket_host_test.cpp
  LIBS agw_gateway_can)

# Tests on a real vcan interface: one CTest test per executable, run through scripts/vcan-run
# (host vcan, or a user-mode Linux guest). They need to create interfaces and qdiscs
# (CAP_NET_ADMIN; guest root in UML).
add_executable(can_socket_vcan_test tests/can_socket_vcan_test.cpp)
target_link_libraries(can_socket_vcan_test PRIVATE agw_warnings agw_gateway_can
                      agw_gateway_loop agw_test_counting_new GTest::gtest GTest::gtest_main
                      Threads::Threads)
if(AGW_VCAN_TESTS)
  add_test(NAME can_socket_vcan
           COMMAND ${PROJECT_SOURCE_DIR}/scripts/vcan-run --timeout 300 --
                   $<TARGET_FILE:can_socket_vcan_test>)
  set_tests_properties(can_socket_vcan PROPERTIES LABELS vcan RUN_SERIAL TRUE TIMEOUT 360)
endif()
