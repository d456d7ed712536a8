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
