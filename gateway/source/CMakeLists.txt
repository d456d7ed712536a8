# gateway/source — sample sources behind gateway::source::SampleSource (sample_source.hpp).
add_library(agw_source_api STATIC src/sample_source.cpp)
target_link_libraries(agw_source_api PUBLIC agw_warnings)

add_subdirectory(hw)        # the real sensor through IIO + GPIO
add_subdirectory(sim)       # the calib sensor model, paced in real time
add_subdirectory(replay)    # a samples CSV, paced by its t_s
