# WMR_FUZZ: the libFuzzer build (tools/run-fuzz, build/fuzz, CC=clang CXX=clang++).
# Every target is compiled with libFuzzer's coverage instrumentation plus
# AddressSanitizer and UndefinedBehaviorSanitizer, so that the decoders the
# fuzz targets call (firmware/, hal/) are instrumented too; tests/fuzz then
# links its fuzz_<target> executables with -fsanitize=fuzzer.
option(WMR_FUZZ "libFuzzer build (clang only): instrument everything, build tests/fuzz's fuzz_<target>" OFF)
if(WMR_FUZZ)
  if(NOT CMAKE_C_COMPILER_ID STREQUAL "Clang" OR NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "WMR_FUZZ needs clang (CC=clang CXX=clang++); the C compiler is "
                        "${CMAKE_C_COMPILER_ID}, the C++ compiler ${CMAKE_CXX_COMPILER_ID}")
  endif()
  if(WMR_SANITIZE)
    message(FATAL_ERROR "WMR_FUZZ already adds ASan + UBSan: leave WMR_SANITIZE OFF")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()
