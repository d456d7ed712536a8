# gateway/ — the angle-gateway daemon.
add_subdirectory(can)
add_subdirectory(store)
add_subdirectory(security)
add_subdirectory(commands)
