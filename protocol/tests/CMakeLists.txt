# protocol/tests — codec, E2E and candump tests (black box, through the public headers).
agw_add_gtest(agw_protocol_codec_test SOURCES codec_test.cpp LIBS agw_protocol)
agw_add_gtest(agw_protocol_codec_property_test SOURCES codec_property_test.cpp LIBS agw_protocol)
agw_add_gtest(agw_protocol_e2e_test SOURCES e2e_test.cpp LIBS agw_protocol)
agw_add_gtest(agw_protocol_candump_test SOURCES candump_test.cpp LIBS agw_protocol)
agw_add_gtest(agw_protocol_codec_corpus_test SOURCES codec_corpus_test.cpp
  LIBS agw_protocol nlohmann_json::nlohmann_json LABELS corpus)
