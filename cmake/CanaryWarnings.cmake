# Warnings as an INTERFACE target, linked PRIVATE by every project target.
add_library(canary_warnings INTERFACE)
target_compile_options(canary_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow=local -Wnon-virtual-dtor
  -Werror=return-type -Werror=reorder -Werror=switch -Werror=uninitialized
  -Werror=format-security
  # GCC 12 reports false maybe-uninitialized positives inside std::variant at -O2.
  -Wno-error=maybe-uninitialized -Wno-maybe-uninitialized)
if(CANARY_WERROR)
  target_compile_options(canary_warnings INTERFACE -Werror)
endif()
