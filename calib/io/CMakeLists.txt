# calib/io — file formats: samples CSV, ANGLES.csv, scenario TOML, PARAMS.json. See DESIGN.md.
add_library(agw_calib_io STATIC
  src/angles_csv.cpp
  src/calibration_json.cpp
  src/error.cpp
  src/params_json.cpp
  src/samples_csv.cpp
  src/scenario_toml.cpp
  src/toml_reader.cpp)
target_link_libraries(agw_calib_io
  PUBLIC agw_warnings agw_common agw_calib_sim nlohmann_json::nlohmann_json
  PRIVATE fmt::fmt tomlplusplus::tomlplusplus)

add_subdirectory(tests)
add_subdirectory(bench)
