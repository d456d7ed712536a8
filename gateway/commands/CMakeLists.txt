# gateway/commands — the CalCommand state machine on typed values, its engine interface, the
# sampling-thread hand-over and (command_frames) the CanFrame mapping (see DESIGN.md).
add_library(agw_gateway_commands STATIC
  src/command_types.cpp
  src/command_state_machine.cpp
  src/command_frames.cpp
  src/job_runner.cpp
  src/parameters.cpp)
target_link_libraries(agw_gateway_commands
  PUBLIC agw_warnings agw_gateway_store agw_gateway_security agw_protocol Threads::Threads
  PRIVATE fmt::fmt)

agw_add_gtest(agw_gateway_commands_test
  SOURCES tests/state_table_test.cpp tests/command_machine_test.cpp tests/parameters_test.cpp
          tests/triple_buffer_test.cpp tests/command_frames_test.cpp
  LIBS agw_gateway_commands agw_dbc OpenSSL::Crypto fmt::fmt)

# The CalibrationEngine on agw_calib, in its own library so that the state machine does not
# depend on the calib math.
add_library(agw_gateway_calib_engine STATIC src/calib_core_engine.cpp)
target_link_libraries(agw_gateway_calib_engine PUBLIC agw_gateway_commands agw_calib)

agw_add_gtest(agw_gateway_calib_engine_test
  SOURCES tests/calib_core_engine_test.cpp
  LIBS agw_gateway_calib_engine agw_calib_sim)

# Own binary: it replaces the global operator new to count allocations.
agw_add_gtest(agw_gateway_sampling_alloc_test
  SOURCES tests/sampling_path_alloc_test.cpp
  LIBS agw_gateway_calib_engine OpenSSL::Crypto agw_test_counting_new)

agw_add_benchmark(agw_gateway_handover_bench
  SOURCES bench/handover_bench.cpp
  LIBS agw_gateway_commands)
