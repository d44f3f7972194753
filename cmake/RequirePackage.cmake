# nerf_require_package(NAME DEBIAN_PACKAGE [find_package args...])
# Finds a dependency and, when it is missing, stops with the Debian package that provides it.
macro(nerf_require_package name debian_package)
  find_package(${name} ${ARGN} QUIET)
  if(NOT ${name}_FOUND)
    message(FATAL_ERROR
      "Missing dependency ${name}. Install it with: apt-get install ${debian_package}\n"
      "(or run scripts/install-deps.sh, which installs every dependency).")
  endif()
endmacro()

# nerf_require_program(VAR PROGRAM DEBIAN_PACKAGE): a run-time tool; warns (does not fail) when absent,
# since only the stages that call it need it.
macro(nerf_require_program var program debian_package)
  find_program(${var} ${program})
  if(NOT ${var})
    message(WARNING "${program} not found: the stages that need it will fail. "
                    "Install it with: apt-get install ${debian_package}")
    set(${var} ${program})
  endif()
endmacro()
