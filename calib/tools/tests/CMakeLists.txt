# Black-box tests of the angle-calib binary: exit status, messages, files written or not.
agw_add_gtest(agw_calib_tools_cli_test
  SOURCES cli_test.cpp
  LIBS agw_calib_io
  LABELS calib tools)
target_compile_definitions(agw_calib_tools_cli_test PRIVATE
  ANGLE_CALIB_EXE="$<TARGET_FILE:angle-calib>")
add_dependencies(agw_calib_tools_cli_test angle-calib)

# Internal tests of the report figures.
agw_add_gtest(agw_calib_tools_report_test
  SOURCES report_test.cpp
  LIBS agw_calib_tools
  LABELS calib tools)
