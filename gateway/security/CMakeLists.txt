# gateway/security — seed/key session (UDS 0x27 style), key file, HMAC-SHA256 key (see DESIGN.md).
add_library(agw_gateway_security STATIC
  src/secret.cpp
  src/security_session.cpp)
target_link_libraries(agw_gateway_security
  PUBLIC agw_warnings
  PRIVATE fmt::fmt OpenSSL::Crypto)

agw_add_gtest(agw_gateway_security_test
  SOURCES tests/security_session_test.cpp tests/secret_test.cpp
  LIBS agw_gateway_security OpenSSL::Crypto)
