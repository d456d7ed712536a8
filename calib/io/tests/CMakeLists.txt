agw_add_gtest(agw_calib_io_test
  SOURCES samples_csv_test.cpp angles_csv_test.cpp scenario_toml_test.cpp params_json_test.cpp
  LIBS agw_calib_io agw_calib_sim
  LABELS calib)
