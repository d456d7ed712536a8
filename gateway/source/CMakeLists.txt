# gateway/source — sample sources behind gateway::SampleSource (sample_source.hpp).
add_library(agw_source_api INTERFACE)
target_link_libraries(agw_source_api INTERFACE agw_warnings)

add_subdirectory(hw)        # the real sensor through IIO + GPIO
