# calib/io — file formats: samples CSV, ANGLES.csv, scenario TOML, PARAMS.json. See DESIGN.md.
add_library(agw_calib_io STATIC
  angles_csv.cpp
  calibration_json.cpp
  error.cpp
  params_json.cpp
  samples_csv.cpp
  scenario_toml.cpp
  toml_reader.cpp)
target_link_libraries(agw_calib_io
  PUBLIC agw_warnings agw_common agw_calib_sim nlohmann_json::nlohmann_json
  PRIVATE fmt::fmt tomlplusplus::tomlplusplus)

add_subdirectory(tests)
add_subdirectory(bench)
