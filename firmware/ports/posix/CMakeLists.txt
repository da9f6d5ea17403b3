# POSIX port: the firmware as a Linux process (simulation, CI, Linux single-board computers).
# stride_posix_hal: the HAL implementations (UART over serial/PTY/TCP, clock) any POSIX
# executable links; stride_dxl_probe: the servo-bus driver test bench. Every other .c here
# belongs to the firmware executable stride_fw.
add_library(stride_posix_hal STATIC stride_posix_uart.c stride_posix_clock.c)
target_include_directories(stride_posix_hal PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/../../hal)

add_executable(stride_dxl_probe stride_dxl_probe.c posix_model_file.c)
target_link_libraries(stride_dxl_probe PRIVATE stride_posix_hal stride_drivers stride_core stride_model_default m)

file(GLOB STRIDE_POSIX_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
list(REMOVE_ITEM STRIDE_POSIX_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/stride_posix_uart.c
  ${CMAKE_CURRENT_SOURCE_DIR}/stride_posix_clock.c
  ${CMAKE_CURRENT_SOURCE_DIR}/stride_dxl_probe.c)
if(STRIDE_POSIX_SOURCES)
  add_executable(stride_fw ${STRIDE_POSIX_SOURCES})
  target_link_libraries(stride_fw PRIVATE stride_app stride_core stride_drivers stride_model_default stride_posix_hal m)
endif()
add_subdirectory(tools)
