# calib/ — signal-chain math and the sensor model. No I/O in agw_calib and agw_calib_sim;
# file formats live in calib/io, the command-line tool in calib/tools.

# The forward sensor model (TIMSS-like simulator).
add_subdirectory(sim)

# ---- agw_calib: estimators and the run-time path --------------------------
add_library(agw_calib STATIC
  src/angle_processor.cpp
  src/calibrate.cpp
  src/electrical.cpp
  src/ellipse_fit.cpp
  src/field_angle_tracker.cpp
  src/fit_error.cpp
  src/harmonic_fit.cpp
  src/minmax_estimator.cpp
  src/motion_fit.cpp
  src/multipoint_table.cpp
  src/ripple_search.cpp)
target_link_libraries(agw_calib PUBLIC agw_warnings PRIVATE Eigen3::Eigen kissfft::kissfft)
# -O3: the per-sample path has a 50 ns budget (agw_calib_bench); -O2 leaves ~20 % on the table.
target_compile_options(agw_calib PRIVATE $<$<CONFIG:RelWithDebInfo,Release>:-O3>)
set_target_properties(agw_calib PROPERTIES POSITION_INDEPENDENT_CODE ON)

# ---- file formats and the angle-calib tool ---------------------------------
add_subdirectory(io)
add_subdirectory(tools)

# ---- tests and benchmarks of agw_calib ---------------------------------------
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tests/CMakeLists.txt)
  add_subdirectory(tests)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
