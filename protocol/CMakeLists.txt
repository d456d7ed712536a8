# protocol/ — DBC model, parser and writer (protocol/dbc), signal codec, E2E, candump formats.
add_subdirectory(dbc)

# ---- agw_protocol: codec, E2E, candump formats (no I/O, no SocketCAN) ------------------------
add_library(agw_protocol STATIC
  errors.cpp
  codec.cpp
  e2e.cpp
  candump.cpp)
target_link_libraries(agw_protocol PUBLIC agw_warnings agw_dbc PRIVATE fmt::fmt)
if(AGW_BUILD_FUZZERS)
  # Instrumented for coverage so that it guides the fuzzers in protocol/fuzz.
  target_compile_options(agw_protocol PRIVATE -fsanitize=fuzzer-no-link,address,undefined
                                              -fno-omit-frame-pointer)
  target_link_options(agw_protocol INTERFACE -fsanitize=address,undefined)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 16)
    # clang < 16 cannot compile libstdc++ 12's <expected>: see protocol/fuzz/compat/expected.
    target_include_directories(agw_protocol SYSTEM BEFORE PUBLIC
                               ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/compat)
  endif()
endif()

add_subdirectory(tools)
add_subdirectory(tests)
add_subdirectory(bench)
if(AGW_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
