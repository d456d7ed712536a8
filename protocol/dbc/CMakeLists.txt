# protocol/dbc — DBC model, parser and writer (see DESIGN.md).
add_library(agw_dbc STATIC
  src/model.cpp
  src/diagnostic.cpp
  src/text_encoding.cpp
  src/parser.cpp
  src/resolve.cpp
  src/layout_check.cpp
  src/writer.cpp)
target_link_libraries(agw_dbc PUBLIC agw_warnings PRIVATE fmt::fmt)

agw_add_gtest(agw_dbc_test
  SOURCES tests/parser_test.cpp tests/writer_test.cpp tests/text_encoding_test.cpp
  LIBS agw_dbc
  LABELS dbc)
agw_add_gtest(agw_dbc_corpus_test
  SOURCES tests/corpus_test.cpp
  LIBS agw_dbc nlohmann_json::nlohmann_json
  LABELS dbc;corpus)
