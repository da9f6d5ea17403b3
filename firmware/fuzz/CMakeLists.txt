# libFuzzer targets (docs/reliability.md): every fuzz_*.c here is one executable, built only
# with -DSTRIDE_FUZZ=ON (clang; the whole build then carries ASan + UBSan + coverage).
# `make fuzz` / `make test` build the fuzz_targets target in build/fuzz and run them on the
# committed seeds (corpus/<name>/) and regression inputs (regressions/<name>/).
file(GLOB STRIDE_FUZZERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.c)
add_custom_target(fuzz_targets)
foreach(src ${STRIDE_FUZZERS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${name} PRIVATE stride_app stride_drivers stride_core stride_model_default m)
  add_dependencies(fuzz_targets ${name})
endforeach()
# the POSIX model file reader is part of the port, not of a library
target_sources(fuzz_model_file PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../ports/posix/posix_model_file.c)
target_include_directories(fuzz_model_file PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../ports/posix)
