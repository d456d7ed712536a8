# protocol/ — DBC model, parser and writer (protocol/dbc), signal codec, E2E, candump formats.
add_subdirectory(dbc)
add_subdirectory(tools)
