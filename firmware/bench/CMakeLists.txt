# Benchmark drivers: every bench_*.c here is one executable run by `make bench`
# (host/stride/benchmarks/). Built -O2 like the firmware; never run by ctest.
file(GLOB STRIDE_BENCHES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.c)
foreach(src ${STRIDE_BENCHES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE stride_core stride_drivers stride_model_default m)
endforeach()

# bench_tick times the controller's stages in place: the stage functions stride_ctl_tick
# calls are wrapped at link time (stride_tick_probe.h, the options in stride_tick_probe.wrap,
# shared with the STM32F4 bench image); nothing changes in firmware/core.
target_sources(bench_tick PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/stride_tick_probe.c)
target_include_directories(bench_tick PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_options(bench_tick PRIVATE "@${CMAKE_CURRENT_SOURCE_DIR}/stride_tick_probe.wrap")
set_property(TARGET bench_tick APPEND PROPERTY LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/stride_tick_probe.wrap)
