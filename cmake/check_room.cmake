# cmake -DROOM=r -DUSES=a|b -DFILES=f1|f2 -DSTAMP=file -P check_room.cmake
# Fails, naming the file and the line, when a file of engine/ROOM includes
# a header of an engine room that ROOM may not use (engine/CMakeLists.txt).
string(REPLACE "|" ";" USES "${USES}")
string(REPLACE "|" ";" FILES "${FILES}")
set(allowed ${ROOM} ${USES})
foreach(file ${FILES})
  file(STRINGS ${file} lines REGEX "^#include \"engine/")
  foreach(line ${lines})
    string(REGEX MATCH "engine/([a-z_]+)/" match "${line}")
    set(used ${CMAKE_MATCH_1})
    if(NOT used)
      message(FATAL_ERROR "${file}: ${line}: engine headers live in a room (engine/ROOM/...)")
    endif()
    list(FIND allowed ${used} found)
    if(found EQUAL -1)
      message(FATAL_ERROR "${file}: ${line}: engine/${ROOM} may use only engine/{${allowed}} "
                          "(engine/CMakeLists.txt); the dependencies between rooms run one way")
    endif()
  endforeach()
endforeach()
file(TOUCH ${STAMP})
