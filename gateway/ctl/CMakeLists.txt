# gateway/ctl — angle-gateway-ctl, the tester's client (calibrate, unlock, status, params …).
add_library(agw_gateway_ctl STATIC
  src/cal_protocol.cpp
  src/session.cpp
  src/socket_link.cpp
  src/status_model.cpp
  src/render.cpp
  src/explain.cpp
  src/options.cpp
  src/commands.cpp
  src/calibration.cpp)
target_link_libraries(agw_gateway_ctl
  PUBLIC agw_warnings agw_protocol agw_dbc agw_gateway_commands agw_gateway_can agw_gateway_loop agw_gateway_security
  PRIVATE agw_calib fmt::fmt nlohmann_json::nlohmann_json CLI11::CLI11)
target_compile_definitions(agw_gateway_ctl PRIVATE
  AGW_CTL_BUILD_DIR="${PROJECT_BINARY_DIR}"
  AGW_CTL_SOURCE_DBC="${PROJECT_SOURCE_DIR}/dbc/angle_gateway.dbc")
# CLI11 2.1 trips GCC 12's -Wnull-dereference inside CLI::detail::split (a false positive).
set_source_files_properties(src/options.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)

add_executable(angle-gateway-ctl src/main.cpp)
target_link_libraries(angle-gateway-ctl PRIVATE agw_gateway_ctl)
install(TARGETS angle-gateway-ctl RUNTIME DESTINATION bin)

add_subdirectory(tests)
