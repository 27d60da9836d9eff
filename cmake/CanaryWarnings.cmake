# Warnings as an INTERFACE target, linked PRIVATE by every project target.
add_library(canary_warnings INTERFACE)
target_compile_options(canary_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wnon-virtual-dtor
  -Werror=return-type -Werror=reorder -Werror=switch -Werror=uninitialized
  -Werror=format-security
  # GCC only (the sanitizer tree is clang): GCC 12 reports false
  # maybe-uninitialized positives inside std::variant at -O2.
  "$<$<CXX_COMPILER_ID:GNU>:-Wshadow=local;-Wno-error=maybe-uninitialized;-Wno-maybe-uninitialized>"
  # Clang only: the locking rules written as annotations
  # (common/thread_annotations.h) are checked.
  "$<$<CXX_COMPILER_ID:Clang>:-Wthread-safety>")
if(CANARY_WERROR)
  target_compile_options(canary_warnings INTERFACE -Werror)
endif()
