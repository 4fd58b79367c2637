# Warnings apply to project code only: third-party headers come in as SYSTEM
# includes through their imported targets, so -Werror never fires on them.
add_library(thermoform_warnings INTERFACE)
add_library(thermoform::warnings ALIAS thermoform_warnings)
target_compile_options(thermoform_warnings INTERFACE
  $<$<COMPILE_LANG_AND_ID:CXX,GNU,Clang>:-Wall -Wextra -Wpedantic -Werror>)
