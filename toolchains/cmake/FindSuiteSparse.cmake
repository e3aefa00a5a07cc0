# FindSuiteSparse.cmake -- find SuiteSparse libraries that ship no CMake config
# (Debian 12 / Ubuntu 22.04: SuiteSparse 5.x).
#
# Usage:
#   list(APPEND CMAKE_MODULE_PATH <dir containing this file>)
#   find_package(SuiteSparse REQUIRED COMPONENTS CCOLAMD COLAMD CHOLMOD)
#
# Components: Config AMD CAMD COLAMD CCOLAMD CHOLMOD.
#   Config is always searched (every component links it).
#   CHOLMOD pulls in AMD, CAMD, COLAMD and CCOLAMD as its dependencies.
#   No COMPONENTS given: CHOLMOD (and so everything above).
#
# Imported targets (created only for components that were found):
#   SuiteSparse::Config   libsuitesparseconfig, include dir .../suitesparse
#   SuiteSparse::AMD      SuiteSparse::CAMD
#   SuiteSparse::COLAMD   SuiteSparse::CCOLAMD
#   SuiteSparse::CHOLMOD  INTERFACE deps: AMD CAMD COLAMD CCOLAMD Config
#
# Headers are used as  #include <cholmod.h>  (the include dir is the
# "suitesparse" directory itself, as SuiteSparse 7's own configs do).
#
# Result variables:
#   SuiteSparse_FOUND, SuiteSparse_<Component>_FOUND
#   SuiteSparse_VERSION (from SuiteSparse_config.h)
#   SuiteSparse_INCLUDE_DIRS, SuiteSparse_LIBRARIES (found libraries, plain paths)
#
# Cache variables (may be set to override the search):
#   SuiteSparse_INCLUDE_DIR, SuiteSparse_<Component>_LIBRARY
# Hints: SuiteSparse_ROOT (CMake variable or environment variable; honoured by
# find_package itself when the caller's policy CMP0074 is NEW, i.e.
# cmake_minimum_required(VERSION 3.12) or later).
#
# Cross compiling: plain find_path/find_library, so CMAKE_FIND_ROOT_PATH and
# CMAKE_LIBRARY_ARCHITECTURE from the toolchain file select e.g.
# /usr/lib/aarch64-linux-gnu/libcholmod.so.
#
# Does not depend on the calling project (no PROJECT_SOURCE_DIR etc.), so it can
# be installed next to a package config and used through find_dependency().

cmake_policy(PUSH)
cmake_policy(SET CMP0057 NEW) # if(IN_LIST)

include(FindPackageHandleStandardArgs)

set(_SuiteSparse_known_components Config AMD CAMD COLAMD CCOLAMD CHOLMOD)

# library base name and header for each component
set(_SuiteSparse_Config_lib  suitesparseconfig)
set(_SuiteSparse_Config_hdr  SuiteSparse_config.h)
set(_SuiteSparse_AMD_lib     amd)
set(_SuiteSparse_AMD_hdr     amd.h)
set(_SuiteSparse_CAMD_lib    camd)
set(_SuiteSparse_CAMD_hdr    camd.h)
set(_SuiteSparse_COLAMD_lib  colamd)
set(_SuiteSparse_COLAMD_hdr  colamd.h)
set(_SuiteSparse_CCOLAMD_lib ccolamd)
set(_SuiteSparse_CCOLAMD_hdr ccolamd.h)
set(_SuiteSparse_CHOLMOD_lib cholmod)
set(_SuiteSparse_CHOLMOD_hdr cholmod.h)

# component -> components it links to
set(_SuiteSparse_Config_deps  "")
set(_SuiteSparse_AMD_deps     Config)
set(_SuiteSparse_CAMD_deps    Config)
set(_SuiteSparse_COLAMD_deps  Config)
set(_SuiteSparse_CCOLAMD_deps Config)
set(_SuiteSparse_CHOLMOD_deps AMD CAMD COLAMD CCOLAMD Config)

set(_SuiteSparse_requested ${SuiteSparse_FIND_COMPONENTS})
set(_SuiteSparse_required_vars SuiteSparse_INCLUDE_DIR SuiteSparse_Config_LIBRARY)
if(NOT _SuiteSparse_requested)
  # FPHSA(HANDLE_COMPONENTS) checks only components that were asked for, so the
  # default one is made a required variable instead.
  set(_SuiteSparse_requested CHOLMOD)
  list(APPEND _SuiteSparse_required_vars SuiteSparse_CHOLMOD_LIBRARY)
endif()

# requested components plus their dependencies, dependencies first
set(_SuiteSparse_search Config)
foreach(_ss_c IN LISTS _SuiteSparse_requested)
  if(_ss_c IN_LIST _SuiteSparse_known_components)
    foreach(_ss_d IN LISTS _SuiteSparse_${_ss_c}_deps _ss_c)
      if(NOT _ss_d IN_LIST _SuiteSparse_search)
        list(APPEND _SuiteSparse_search ${_ss_d})
      endif()
    endforeach()
  else()
    set(SuiteSparse_${_ss_c}_FOUND FALSE)
    if(NOT SuiteSparse_FIND_QUIETLY)
      message(STATUS "FindSuiteSparse: unknown component '${_ss_c}' "
                     "(known: ${_SuiteSparse_known_components})")
    endif()
  endif()
endforeach()

# --- headers --------------------------------------------------------------
find_path(SuiteSparse_INCLUDE_DIR
  NAMES SuiteSparse_config.h
  PATH_SUFFIXES suitesparse include/suitesparse include
  DOC "Directory containing SuiteSparse_config.h, cholmod.h, ...")
mark_as_advanced(SuiteSparse_INCLUDE_DIR)

set(SuiteSparse_VERSION "")
if(SuiteSparse_INCLUDE_DIR AND EXISTS "${SuiteSparse_INCLUDE_DIR}/SuiteSparse_config.h")
  file(STRINGS "${SuiteSparse_INCLUDE_DIR}/SuiteSparse_config.h" _ss_version_lines
       REGEX "^#define[ \t]+SUITESPARSE_(MAIN|SUB|SUBSUB)_VERSION[ \t]+[0-9]+")
  foreach(_ss_part MAIN SUB SUBSUB)
    set(_ss_${_ss_part} "")
    foreach(_ss_line IN LISTS _ss_version_lines)
      if(_ss_line MATCHES "SUITESPARSE_${_ss_part}_VERSION[ \t]+([0-9]+)")
        set(_ss_${_ss_part} "${CMAKE_MATCH_1}")
      endif()
    endforeach()
  endforeach()
  if(NOT _ss_MAIN STREQUAL "" AND NOT _ss_SUB STREQUAL "")
    set(SuiteSparse_VERSION "${_ss_MAIN}.${_ss_SUB}")
    if(NOT _ss_SUBSUB STREQUAL "")
      string(APPEND SuiteSparse_VERSION ".${_ss_SUBSUB}")
    endif()
  endif()
  unset(_ss_version_lines)
  unset(_ss_line)
  unset(_ss_MAIN)
  unset(_ss_SUB)
  unset(_ss_SUBSUB)
endif()

# --- libraries --------------------------------------------------------------
set(SuiteSparse_INCLUDE_DIRS "")
set(SuiteSparse_LIBRARIES "")
if(SuiteSparse_INCLUDE_DIR)
  set(SuiteSparse_INCLUDE_DIRS "${SuiteSparse_INCLUDE_DIR}")
endif()

foreach(_ss_c IN LISTS _SuiteSparse_search)
  find_library(SuiteSparse_${_ss_c}_LIBRARY
    NAMES ${_SuiteSparse_${_ss_c}_lib}
    DOC "SuiteSparse ${_ss_c} library")
  mark_as_advanced(SuiteSparse_${_ss_c}_LIBRARY)

  set(SuiteSparse_${_ss_c}_FOUND FALSE)
  if(SuiteSparse_INCLUDE_DIR AND SuiteSparse_${_ss_c}_LIBRARY
     AND EXISTS "${SuiteSparse_INCLUDE_DIR}/${_SuiteSparse_${_ss_c}_hdr}")
    set(SuiteSparse_${_ss_c}_FOUND TRUE)
    foreach(_ss_d IN LISTS _SuiteSparse_${_ss_c}_deps)
      if(NOT SuiteSparse_${_ss_d}_FOUND)
        set(SuiteSparse_${_ss_c}_FOUND FALSE)
      endif()
    endforeach()
  endif()

  if(SuiteSparse_${_ss_c}_FOUND)
    list(APPEND SuiteSparse_LIBRARIES "${SuiteSparse_${_ss_c}_LIBRARY}")
    # Guard: find_package() may run several times (own project + find_dependency).
    if(NOT TARGET SuiteSparse::${_ss_c})
      add_library(SuiteSparse::${_ss_c} UNKNOWN IMPORTED)
      set_target_properties(SuiteSparse::${_ss_c} PROPERTIES
        IMPORTED_LOCATION "${SuiteSparse_${_ss_c}_LIBRARY}"
        IMPORTED_LINK_INTERFACE_LANGUAGES "C"
        INTERFACE_INCLUDE_DIRECTORIES "${SuiteSparse_INCLUDE_DIR}")
      set(_ss_link "")
      foreach(_ss_d IN LISTS _SuiteSparse_${_ss_c}_deps)
        list(APPEND _ss_link SuiteSparse::${_ss_d})
      endforeach()
      if(_ss_link)
        set_property(TARGET SuiteSparse::${_ss_c} PROPERTY
          INTERFACE_LINK_LIBRARIES "${_ss_link}")
      endif()
      unset(_ss_link)
    endif()
  endif()
endforeach()

# Dependencies first in the search order; reverse so that a plain
# target_link_libraries(... ${SuiteSparse_LIBRARIES}) also links in order.
if(SuiteSparse_LIBRARIES)
  list(REVERSE SuiteSparse_LIBRARIES)
endif()

find_package_handle_standard_args(SuiteSparse
  REQUIRED_VARS ${_SuiteSparse_required_vars}
  VERSION_VAR SuiteSparse_VERSION
  HANDLE_COMPONENTS)

unset(_ss_c)
unset(_ss_d)
unset(_ss_part)
unset(_SuiteSparse_search)
unset(_SuiteSparse_requested)
unset(_SuiteSparse_required_vars)
foreach(_ss_c IN LISTS _SuiteSparse_known_components)
  unset(_SuiteSparse_${_ss_c}_lib)
  unset(_SuiteSparse_${_ss_c}_hdr)
  unset(_SuiteSparse_${_ss_c}_deps)
endforeach()
unset(_ss_c)
unset(_SuiteSparse_known_components)

cmake_policy(POP)
