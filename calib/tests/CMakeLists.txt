# calib/tests — agw_calib tests. Black-box API tests (api_*), white-box tests (*_internal_test,
# they may include calib/src/), the accuracy acceptance test, and the allocation test (own binary:
# it replaces operator new).
agw_add_gtest(agw_calib_api_test
  SOURCES api_electrical_test.cpp api_mechanical_test.cpp api_processor_test.cpp
          api_selfcal_test.cpp
  LIBS agw_calib agw_calib_sim
  LABELS calib)
agw_add_gtest(agw_calib_internal_test
  SOURCES math_internal_test.cpp
  LIBS agw_calib agw_calib_sim
  LABELS calib)
agw_add_gtest(agw_calib_accuracy_test
  SOURCES accuracy_test.cpp
  LIBS agw_calib_accuracy
  LABELS calib)
agw_add_gtest(agw_calib_alloc_test
  SOURCES no_alloc_test.cpp
  LIBS agw_calib agw_calib_sim agw_test_counting_new
  LABELS calib)
