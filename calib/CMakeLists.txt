# calib/ — signal-chain math and the sensor model. No I/O in agw_calib and agw_calib_sim;
# file formats live in calib/io, the command-line tool in calib/tools.

# The forward sensor model (TIMSS-like simulator).
add_subdirectory(sim)

# ---- agw_calib: estimators and the run-time path --------------------------
add_library(agw_calib INTERFACE)
target_link_libraries(agw_calib INTERFACE agw_warnings)

# ---- file formats and the angle-calib tool ---------------------------------
add_subdirectory(io)
add_subdirectory(tools)
