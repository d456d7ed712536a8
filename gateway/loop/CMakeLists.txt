# gateway/loop — EventLoop: epoll + timerfd + signalfd (see DESIGN.md).
add_library(agw_gateway_loop STATIC src/event_loop.cpp)
target_link_libraries(agw_gateway_loop PUBLIC agw_warnings agw_common)

agw_add_gtest(agw_gateway_loop_test SOURCES tests/event_loop_test.cpp LIBS agw_gateway_loop agw_test_counting_new)

agw_add_benchmark(agw_gateway_loop_bench SOURCES bench/event_loop_bench.cpp
                  LIBS agw_gateway_loop Threads::Threads)
