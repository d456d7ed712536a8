# protocol/tools — dbc-tool: decode candump logs, encode frames, dump layouts, check DBC files.
# The report formatting and the stream I/O are a library of their own, so that tests (and the
# allocation test of the decode path) link them without the command line.
add_library(agw_dbc_tool_report STATIC src/frame_report.cpp src/stream_io.cpp)
target_link_libraries(agw_dbc_tool_report PUBLIC agw_warnings agw_protocol
                      nlohmann_json::nlohmann_json PRIVATE fmt::fmt)
add_executable(dbc-tool src/dbc_tool.cpp src/e2e_report.cpp)
target_link_libraries(dbc-tool PRIVATE agw_warnings agw_dbc_tool_report CLI11::CLI11 fmt::fmt)
install(TARGETS dbc-tool RUNTIME DESTINATION bin)
# GCC 12 at -O2 reports a false "potential null pointer dereference" inside CLI11 2.1's
# CLI::detail::split (std::string moves in vector growth); it is not in our code.
set_source_files_properties(src/dbc_tool.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
