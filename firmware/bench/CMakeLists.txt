# Benchmark drivers: every bench_*.c here is one executable run by `make bench`
# (host/stride/benchmarks/). Built -O2 like the firmware; never run by ctest.
file(GLOB STRIDE_BENCHES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.c)
foreach(src ${STRIDE_BENCHES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE stride_core stride_drivers stride_model_default m)
endforeach()
