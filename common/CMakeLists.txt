# common/ — the few helpers every layer needs and no layer owns: the clock read (clock.hpp,
# header only) and whole-file reading / atomic file writing (text_file.hpp). See DESIGN.md.
add_library(agw_common STATIC src/text_file.cpp)
target_link_libraries(agw_common PUBLIC agw_warnings PRIVATE fmt::fmt)

agw_add_gtest(agw_common_test SOURCES tests/text_file_test.cpp tests/clock_test.cpp
              LIBS agw_common)
# fsync(2) replaced by a recorder: a binary of its own.
agw_add_gtest(agw_common_sync_test SOURCES tests/text_file_sync_test.cpp LIBS agw_common)
