# gateway/app tests: configuration (host), the command line (host, no CAN needed), and a smoke
# test of the daemon on vcan0 through scripts/vcan-run (label vcan).
agw_add_gtest(agw_gateway_app_test SOURCES config_test.cpp process_test.cpp LIBS agw_gateway_app)

add_test(NAME angle_gateway_cli
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:angle-gateway>
                 ${PROJECT_SOURCE_DIR})
set_tests_properties(angle_gateway_cli PROPERTIES LABELS "unit" TIMEOUT 60)

if(AGW_VCAN_TESTS)
  add_test(NAME angle_gateway_vcan_smoke
           COMMAND ${PROJECT_SOURCE_DIR}/scripts/vcan-run --timeout 240 --
                   ${CMAKE_CURRENT_SOURCE_DIR}/vcan_smoke.sh $<TARGET_FILE:angle-gateway>
                   $<TARGET_FILE:dbc-tool> ${PROJECT_SOURCE_DIR})
  set_tests_properties(angle_gateway_vcan_smoke PROPERTIES LABELS vcan RUN_SERIAL TRUE
                       TIMEOUT 300)
endif()
