# protocol/fuzz — libFuzzer targets (clang only; a separate build dir with AGW_BUILD_FUZZERS=ON,
# see scripts/fuzz, which builds and runs every target named *_fuzz).
foreach(target candump_fuzz codec_fuzz)
  add_executable(${target} ${target}.cpp)
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined
                                           -fno-omit-frame-pointer)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${target} PRIVATE agw_warnings agw_protocol)
endforeach()
