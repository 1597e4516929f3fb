# Header mirrors of taskqp's build (included by CMakeLists.txt; taskqp_mirror is also
# run alone by tests/test_build_support.py with `cmake -P`).
#
# pip builds in a fresh temporary environment each time, so the headers of the
# build requirements (Eigen, nanobind) sit at a new path with new time stamps on
# every install, and a kept build directory would still recompile every file.
# They are mirrored into the build directory instead: a file is rewritten only
# when its content differs (so a new Eigen is still rebuilt against), and a file
# gone from the source is removed from the mirror.
function(taskqp_mirror src dst)
  file(GLOB_RECURSE _wanted RELATIVE "${src}" "${src}/*")
  list(FILTER _wanted EXCLUDE REGEX "__pycache__")
  file(GLOB_RECURSE _stale RELATIVE "${dst}" "${dst}/*")
  if(_wanted)
    list(REMOVE_ITEM _stale ${_wanted})
  endif()
  foreach(_file IN LISTS _stale)
    file(REMOVE "${dst}/${_file}")
  endforeach()
  foreach(_file IN LISTS _wanted)
    get_filename_component(_dir "${dst}/${_file}" DIRECTORY)
    file(MAKE_DIRECTORY "${_dir}")
    file(COPY_FILE "${src}/${_file}" "${dst}/${_file}" ONLY_IF_DIFFERENT)
  endforeach()
endfunction()

# The same for the headers of a cmeel prefix (Pinocchio, coal, Boost: libraries the
# modules link). Its path differs between the first install into an empty environment
# (pip's temporary build environment) and every later one (the target environment),
# and with it every compile command that includes them: mirrored, the commands stay
# and the files compiled against them are rebuilt only when a header's content changes
# (a new version). The imported targets that include from the prefix are pointed at
# the mirror (their libraries stay where they are: linking again is cheap).
# One mirror serves both modules (normally one prefix has Pinocchio and coal); the
# name does not say which environment it came from, else the first install and the
# next would still compile against different paths.
function(taskqp_mirror_prefix_headers prefix)
  get_property(_mirrored GLOBAL PROPERTY TASKQP_MIRRORED_PREFIX)
  if("${_mirrored}" STREQUAL "" OR "${_mirrored}" STREQUAL "${prefix}")
    set(_mirror "${TASKQP_DEPS}/cmeel/include")
  else()  # two prefixes in one build: the second has its own mirror
    set(_mirror "${TASKQP_DEPS}/cmeel-second/include")
  endif()
  if(NOT "${_mirrored}" STREQUAL "${prefix}")
    taskqp_mirror("${prefix}/include" "${_mirror}")
  endif()
  if("${_mirrored}" STREQUAL "")
    set_property(GLOBAL PROPERTY TASKQP_MIRRORED_PREFIX "${prefix}")
  endif()
  get_property(_targets DIRECTORY PROPERTY IMPORTED_TARGETS)
  foreach(_target IN LISTS _targets)
    get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
    if(_dirs)
      string(REPLACE "${prefix}/include" "${_mirror}" _moved "${_dirs}")
      if(NOT _moved STREQUAL _dirs)
        set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_moved}")
      endif()
    endif()
  endforeach()
endfunction()
