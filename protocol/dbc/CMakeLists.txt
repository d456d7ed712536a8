# protocol/dbc — DBC model, parser and writer (see DESIGN.md).
add_library(agw_dbc STATIC
  src/model.cpp
  src/diagnostic.cpp
  src/diagnostic_sink.cpp
  src/text_encoding.cpp
  src/lexer.cpp
  src/statement_parser.cpp
  src/object_statements.cpp
  src/reference_statements.cpp
  src/parser.cpp
  src/resolve.cpp
  src/layout_check.cpp
  src/writer.cpp)
target_link_libraries(agw_dbc PUBLIC agw_warnings PRIVATE agw_common fmt::fmt)

agw_add_gtest(agw_dbc_test
  SOURCES tests/parser_test.cpp tests/writer_test.cpp
  LIBS agw_dbc
  LABELS dbc)
# White-box: the UTF-8 check and the Windows-1252 conversion (src/text_encoding.hpp).
agw_add_gtest(agw_dbc_internal_test
  SOURCES tests/text_encoding_internal_test.cpp
  LIBS agw_dbc
  LABELS dbc)
agw_add_gtest(agw_dbc_corpus_test
  SOURCES tests/corpus_test.cpp
  LIBS agw_dbc nlohmann_json::nlohmann_json
  LABELS dbc;corpus)

agw_add_benchmark(agw_dbc_parse_bench SOURCES bench/parse_bench.cpp LIBS agw_dbc)
if(TARGET agw_dbc_parse_bench)
  target_compile_definitions(agw_dbc_parse_bench PRIVATE
    AGW_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
endif()

# libFuzzer target (clang only): configure a separate build directory with
#   -DCMAKE_CXX_COMPILER=clang++ -DAGW_BUILD_FUZZERS=ON
# The parser library is instrumented too, so that coverage guides the fuzzer.
if(AGW_BUILD_FUZZERS)
  target_compile_options(agw_dbc PRIVATE -fsanitize=fuzzer-no-link,address,undefined
                                         -fno-omit-frame-pointer)
  target_link_options(agw_dbc INTERFACE -fsanitize=address,undefined)
  add_executable(dbc_parser_fuzz fuzz/dbc_parser_fuzz.cpp)
  target_compile_options(dbc_parser_fuzz PRIVATE -fsanitize=fuzzer,address,undefined
                                                 -fno-omit-frame-pointer)
  target_link_options(dbc_parser_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(dbc_parser_fuzz PRIVATE agw_warnings agw_dbc)
endif()
