# calib/sim — the TIMSS-like forward sensor model (no I/O). See DESIGN.md.
add_library(agw_calib_sim STATIC
  src/motion.cpp
  src/scenario.cpp
  src/scenarios.cpp
  src/simulator.cpp)
target_link_libraries(agw_calib_sim PUBLIC agw_warnings PRIVATE fmt::fmt)

add_subdirectory(tests)
add_subdirectory(bench)
