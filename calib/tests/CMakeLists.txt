# calib/tests — agw_calib tests. Black-box API tests (api_*), white-box tests (*_internal_test), the
# accuracy acceptance test, and the allocation test (own binary: it replaces operator new).
agw_add_gtest(agw_calib_api_tests
  SOURCES api_electrical_test.cpp api_mechanical_test.cpp api_processor_test.cpp
          api_selfcal_test.cpp
  LIBS agw_calib agw_calib_sim
  LABELS calib)
agw_add_gtest(agw_calib_internal_tests
  SOURCES math_internal_test.cpp
  LIBS agw_calib agw_calib_sim
  LABELS calib)
agw_add_gtest(agw_calib_accuracy_tests
  SOURCES accuracy_test.cpp
  LIBS agw_calib_accuracy
  LABELS calib)
agw_add_gtest(agw_calib_alloc_tests
  SOURCES no_alloc_test.cpp
  LIBS agw_calib agw_calib_sim agw_test_counting_new
  LABELS calib)
