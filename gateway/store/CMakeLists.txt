# gateway/store — persistent calibration: versioned JSON payload + SHA-256 trailer, saved atomically
# through the FileSystem interface (see DESIGN.md).
add_library(agw_gateway_store STATIC
  src/posix_file_system.cpp
  src/calibration_store.cpp)
target_link_libraries(agw_gateway_store
  PUBLIC agw_warnings
  PRIVATE agw_calib_io fmt::fmt nlohmann_json::nlohmann_json OpenSSL::Crypto)

agw_add_gtest(agw_gateway_store_test
  SOURCES tests/calibration_store_test.cpp tests/store_files_test.cpp
  LIBS agw_gateway_store fmt::fmt)
