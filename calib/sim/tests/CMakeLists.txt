agw_add_gtest(agw_calib_sim_test
  SOURCES model_test.cpp motion_test.cpp hall_counter_test.cpp faults_test.cpp
          scenario_test.cpp
  LIBS agw_calib_sim
  LABELS calib)
# Separate binary: it replaces the global operator new to count allocations.
agw_add_gtest(agw_calib_sim_alloc_test
  SOURCES no_alloc_test.cpp
  LIBS agw_calib_sim agw_test_counting_new
  LABELS calib)
