# protocol/ — DBC model, parser and writer (protocol/dbc), signal codec, E2E, candump formats.
add_subdirectory(dbc)

# ---- agw_protocol: codec, E2E, candump formats (no I/O, no SocketCAN) ------------------------
add_library(agw_protocol STATIC
  src/errors.cpp
  src/codec.cpp
  src/e2e.cpp
  src/e2e_dbc.cpp
  src/candump.cpp)
target_link_libraries(agw_protocol PUBLIC agw_warnings agw_dbc PRIVATE fmt::fmt)
if(AGW_BUILD_FUZZERS)
  # Instrumented for coverage so that it guides the fuzzers in protocol/fuzz.
  target_compile_options(agw_protocol PRIVATE -fsanitize=fuzzer-no-link,address,undefined
                                              -fno-omit-frame-pointer)
  target_link_options(agw_protocol INTERFACE -fsanitize=address,undefined)
endif()

add_subdirectory(tools)
add_subdirectory(tests)
add_subdirectory(bench)
if(AGW_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
