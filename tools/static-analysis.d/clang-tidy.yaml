# clang-tidy configuration of tools/static-analysis (passed with --config-file:
# a .clang-tidy file is not an allowed top-level file). Every check enabled here
# must be clean; a finding is fixed, or suppressed inline with NOLINT(check)
# and the reason beside it.
#
# Enabled: the static analyser (clang-analyzer-*: null dereference, use of
# uninitialised values, dead stores, leaks), bug-prone patterns, CERT C rules
# on unchecked results and signals, performance and portability.
# Left out, with the reason:
#   bugprone-easily-swappable-parameters  the API passes many doubles in a row by design
#                                         (units in names are the guard)
#   bugprone-narrowing-conversions        duplicates -Wconversion, which the build makes an error
#   bugprone-reserved-identifier          flags header guards / CMake-defined macros of our own style
#   clang-analyzer-security.insecureAPI.DeprecatedOrUnsafeBufferHandling
#                                         wants C11 Annex K (memset_s, snprintf_s), which glibc lacks
#   clang-analyzer-security.insecureAPI.strcpy
#                                         same Annex K advice
#   cert-err33-c                          (void) casts on snprintf/fprintf are the project's way to
#                                         say "result ignored on purpose"; the check wants more
#   bugprone-implicit-widening-of-multiplication-result
#                                         duplicates -Wconversion's concerns on sizes
#   clang-analyzer-optin.performance.Padding
#                                         the contract structs (step.h, cia402_master.h) order
#                                         their fields by meaning, as documented; a few bytes of
#                                         padding in structs that exist once are not worth it
Checks: >-
  -*,
  clang-analyzer-*,
  -clang-analyzer-security.insecureAPI.DeprecatedOrUnsafeBufferHandling,
  -clang-analyzer-security.insecureAPI.strcpy,
  -clang-analyzer-optin.performance.Padding,
  bugprone-*,
  -bugprone-easily-swappable-parameters,
  -bugprone-narrowing-conversions,
  -bugprone-reserved-identifier,
  -bugprone-implicit-widening-of-multiplication-result,
  cert-err34-c,
  cert-flp30-c,
  cert-msc30-c,
  cert-msc50-cpp,
  cert-sig30-c,
  cert-str34-c,
  performance-*,
  portability-*
WarningsAsErrors: '*'
HeaderFilterRegex: '/(firmware|hal|sim|tools)/'
FormatStyle: none
