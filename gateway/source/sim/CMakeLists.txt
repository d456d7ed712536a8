# gateway/source/sim — the `sim` source: calib's sensor model paced in real time.
add_library(agw_source_sim STATIC src/sim_source.cpp)
target_link_libraries(agw_source_sim PUBLIC agw_source_api agw_calib_sim)

agw_add_gtest(agw_source_sim_test SOURCES tests/sim_source_test.cpp LIBS agw_source_sim)
