# gateway/source/replay — the `replay:PATH` source: a samples CSV paced by its t_s.
add_library(agw_source_replay STATIC src/replay_source.cpp)
target_link_libraries(agw_source_replay PUBLIC agw_source_api PRIVATE agw_calib_io)

agw_add_gtest(agw_source_replay_test SOURCES tests/replay_source_test.cpp LIBS agw_source_replay)
