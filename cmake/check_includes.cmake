# cmake -DDIR=... -DFORBID=regex -DLAYER=name [-DEXCLUDE=regex] [-DEXCEPT=regex]
#       -P check_includes.cmake
# fails (non-zero) naming the file and line of every forbidden #include; files whose path
# matches EXCLUDE are not checked, includes that match EXCEPT are allowed
file(GLOB_RECURSE files "${DIR}/*.h" "${DIR}/*.cc")
if(EXCLUDE)
  list(FILTER files EXCLUDE REGEX "${EXCLUDE}")
endif()
set(bad "")
foreach(f IN LISTS files)
  file(STRINGS "${f}" lines REGEX "^[ \t]*#[ \t]*include")
  foreach(line IN LISTS lines)
    if(line MATCHES "${FORBID}" AND NOT (EXCEPT AND line MATCHES "${EXCEPT}"))
      string(STRIP "${line}" line)
      list(APPEND bad "${f}: '${line}'")
    endif()
  endforeach()
endforeach()
if(bad)
  list(JOIN bad "\n  " msg)
  message(FATAL_ERROR "layering: ${LAYER} may not include these headers:\n  ${msg}")
endif()
