# POSIX port: the firmware as a Linux process (simulation, CI, Linux single-board computers).
file(GLOB STRIDE_POSIX_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
if(STRIDE_POSIX_SOURCES)
  add_executable(stride_fw ${STRIDE_POSIX_SOURCES})
  target_link_libraries(stride_fw PRIVATE stride_core stride_drivers stride_model_default m)
endif()
add_subdirectory(tools)
