# Strict warnings, as errors, for every target of the project (wmr_warnings(target)).
set(WMR_C_WARNINGS -Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion -Wdouble-promotion
    -Wfloat-equal -Wshadow -Wcast-qual -Wstrict-prototypes -Wmissing-prototypes -Wundef
    -Wformat=2 -Wvla -Werror)
set(WMR_CXX_WARNINGS -Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion -Wdouble-promotion
    -Wfloat-equal -Wshadow -Wcast-qual -Wundef -Wformat=2 -Wnon-virtual-dtor -Wold-style-cast -Werror)

function(wmr_warnings target)
  target_compile_options(${target} PRIVATE
    $<$<COMPILE_LANGUAGE:C>:${WMR_C_WARNINGS}>
    $<$<COMPILE_LANGUAGE:CXX>:${WMR_CXX_WARNINGS}>)
endfunction()
