# Link test board: the host link endpoint over the POSIX transports with a minimal stand-in
# for the controller (host tests talk to it end to end over pty, TCP and slcan).
add_executable(stride_link_echo stride_link_echo.c
  ${CMAKE_CURRENT_SOURCE_DIR}/../link_stream.c
  ${CMAKE_CURRENT_SOURCE_DIR}/../link_slcan.c
  ${CMAKE_CURRENT_SOURCE_DIR}/../link_socketcan.c)
target_include_directories(stride_link_echo PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(stride_link_echo PRIVATE stride_core stride_drivers m)
