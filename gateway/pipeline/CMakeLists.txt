# gateway/pipeline — the per-sample path: AngleProcessor, status, cyclic frames (AngleData,
# Diagnostics) with E2E, the response queue and the frame timing record (see DESIGN.md).
add_library(agw_gateway_pipeline STATIC
  src/cyclic_frames.cpp
  src/response_queue.cpp
  src/frame_timing.cpp
  src/pipeline.cpp)
target_link_libraries(agw_gateway_pipeline
  PUBLIC agw_warnings agw_common agw_calib agw_protocol agw_gateway_can agw_gateway_commands agw_source_api
  PRIVATE fmt::fmt)

agw_add_gtest(agw_gateway_pipeline_test
  SOURCES tests/cyclic_frames_test.cpp tests/pipeline_test.cpp tests/angle_status_test.cpp
          tests/response_queue_test.cpp tests/frame_timing_test.cpp
  LIBS agw_gateway_pipeline agw_source_sim agw_calib_sim agw_dbc)
# Its own executable: it replaces the global operator new.
agw_add_gtest(agw_gateway_pipeline_alloc_test
  SOURCES tests/pipeline_alloc_test.cpp
  LIBS agw_gateway_pipeline agw_gateway_calib_engine agw_source_sim agw_calib_sim agw_dbc
       agw_test_counting_new)
