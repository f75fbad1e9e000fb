# SPDX-License-Identifier: MIT
# clang-tidy check set of libtvid (make tidy: tools/static_analysis.py tidy). Every family that
# applies to C is on, every warning is an error; the exclusions, each with its reason:
#   readability-identifier-length       the code uses the paper's notation: e, u, p, q, k, T, P
#   readability-magic-numbers,          the closed-form inverse ZOH and the numerics are made of
#   cppcoreguidelines-avoid-magic-numbers  literal coefficients (0.5, 4.0, 16 ulps); the tunable
#                                       ones are named macros already
#   bugprone-easily-swappable-parameters  (e, u) sample pairs and (a1, a2) pole pairs are the
#                                       documented API; swapping them is caught by the tests
# cppcoreguidelines-* is C++ guidance; its C-relevant checks (init-variables, narrowing) are kept.
Checks: >
  -*,
  bugprone-*,
  cert-*,
  clang-analyzer-*,
  clang-diagnostic-*,
  concurrency-*,
  cppcoreguidelines-*,
  hicpp-*,
  misc-*,
  performance-*,
  portability-*,
  readability-*,
  -readability-identifier-length,
  -readability-magic-numbers,
  -cppcoreguidelines-avoid-magic-numbers,
  -bugprone-easily-swappable-parameters
WarningsAsErrors: '*'
HeaderFilterRegex: '.*/libtvid/(src|include/tvid)/[^/]*\.h$'
CheckOptions:
  - key: readability-function-cognitive-complexity.Threshold
    value: 25
  - key: readability-function-size.LineThreshold
    value: 80
  # A shift count written as a positive literal (bits >> 24) is not a signed bitwise operand.
  - key: hicpp-signed-bitwise.IgnorePositiveIntegerLiterals
    value: true
