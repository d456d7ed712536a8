# calib/tools — the angle-calib command-line tool. See DESIGN.md.
add_library(agw_calib_tools STATIC src/commands.cpp src/report_svg.cpp)
target_link_libraries(agw_calib_tools
  PUBLIC agw_warnings agw_calib agw_calib_io agw_calib_sim nlohmann_json::nlohmann_json
  PRIVATE fmt::fmt)

add_executable(angle-calib src/main.cpp)
target_link_libraries(angle-calib PRIVATE agw_warnings agw_calib_tools CLI11::CLI11)

add_subdirectory(tests)
