# gateway/source/hw — the real sensor through Linux IIO (ADC) and GPIO (libgpiod 1.6).
# See DESIGN.md.
add_library(agw_source_hw STATIC
  src/hw_status.cpp
  src/scan_format.cpp
  src/sysfs_dir.cpp
  src/iio_device.cpp
  src/gpiod_chip.cpp
  src/edge_timeline.cpp
  src/turns_decoder.cpp
  src/turns_control.cpp
  src/turns_channel.cpp
  src/gpio_inputs.cpp
  src/sleep_line.cpp
  src/pin_mapping.cpp
  src/hw_config.cpp
  src/hw_source.cpp)
target_link_libraries(agw_source_hw PUBLIC agw_source_api agw_warnings fmt::fmt
                      PRIVATE PkgConfig::GPIOD)

# ---- tests (no hardware: a sysfs-like tree + FIFO for IIO, a fake GPIO chip; gpiod_chip_test
# runs the real libgpiod against this machine's /dev)
agw_add_gtest(agw_source_hw_test
  SOURCES tests/scan_format_test.cpp tests/pin_mapping_test.cpp tests/turns_decoder_test.cpp
          tests/turns_control_test.cpp tests/hw_source_iio_test.cpp
          tests/hw_source_gpio_test.cpp tests/gpiod_chip_test.cpp
  LIBS agw_source_hw)
# Its own executable: it replaces the global operator new.
agw_add_gtest(agw_source_hw_alloc_test SOURCES tests/hw_source_alloc_test.cpp
  LIBS agw_source_hw agw_test_counting_new)

agw_add_benchmark(agw_source_hw_bench SOURCES bench/hw_bench.cpp LIBS agw_source_hw)

# ---- the IIO code against a real kernel driver (max1363 on i2c-stub) in the user-mode Linux
# guest of scripts/vcan-run; not a unit test (it boots a kernel, ~10 s). Like every other test
# that boots the guest: label "vcan" (scripts/test runs those serially, after the parallel unit
# step, which excludes them), RUN_SERIAL, and registered only with AGW_VCAN_TESTS.
add_executable(agw_source_hw_kernel_test tests/kernel/hw_kernel_test.cpp)
target_link_libraries(agw_source_hw_kernel_test PRIVATE agw_source_hw GTest::gtest
                      GTest::gtest_main)
# Not in sanitizer builds: ASan cannot map its shadow memory in the UML guest's address space
# (it aborts at start); the same code runs under ASan/UBSan in the unit tests above.
if(AGW_VCAN_TESTS AND NOT AGW_SANITIZE)
  add_test(NAME agw_source_hw_kernel_test
           COMMAND ${PROJECT_SOURCE_DIR}/scripts/vcan-run --mode uml --timeout 300
                   -- $<TARGET_FILE:agw_source_hw_kernel_test>)
  set_tests_properties(agw_source_hw_kernel_test PROPERTIES LABELS "vcan;uml;hw" RUN_SERIAL TRUE
                       TIMEOUT 360)
endif()
