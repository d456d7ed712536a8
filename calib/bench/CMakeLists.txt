# calib/bench — accuracy evaluation (calib-accuracy) and the Google Benchmarks of agw_calib.

# The evaluation harness, shared with calib/tests (accuracy test).
add_library(agw_calib_accuracy STATIC accuracy.cpp)
target_link_libraries(agw_calib_accuracy PUBLIC agw_calib agw_calib_sim agw_warnings)

add_executable(calib-accuracy calib_accuracy.cpp)
target_link_libraries(calib-accuracy PRIVATE agw_calib_accuracy agw_warnings)

# Google Benchmarks of the speed targets: each against a naive baseline in the same run.
agw_add_benchmark(agw_calib_bench SOURCES calib_bench.cpp LIBS agw_calib_accuracy Eigen3::Eigen)
if(TARGET agw_calib_bench)
  # The naive baselines live here: same optimisation level as agw_calib, for a fair comparison.
  target_compile_options(agw_calib_bench PRIVATE $<$<CONFIG:RelWithDebInfo,Release>:-O3>)
endif()
