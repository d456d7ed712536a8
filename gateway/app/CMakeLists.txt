# gateway/app — the angle-gateway executable: configuration, logging, systemd notify, process
# settings and the daemon that wires every part onto one event loop (see gateway/DESIGN.md).
add_library(agw_gateway_app STATIC
  src/config.cpp
  src/config_toml.cpp
  src/log.cpp
  src/sd_notify.cpp
  src/realtime.cpp
  src/daemon.cpp)
target_link_libraries(agw_gateway_app
  PUBLIC agw_warnings agw_common agw_gateway_pipeline agw_source_sim agw_source_replay agw_source_hw
         agw_gateway_loop agw_gateway_can agw_gateway_store agw_gateway_security
         agw_gateway_commands agw_gateway_calib_engine agw_calib_io fmt::fmt
  PRIVATE tomlplusplus::tomlplusplus)

add_executable(angle-gateway src/main.cpp)
target_link_libraries(angle-gateway PRIVATE agw_gateway_app CLI11::CLI11)
install(TARGETS angle-gateway RUNTIME DESTINATION bin)

add_subdirectory(tests)
