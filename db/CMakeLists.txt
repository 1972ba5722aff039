# bipedlab_db: the experiment database (docs/experiment-db.md). Plain C++17 + core + the SQLite3
# C API (Debian libsqlite3-dev) + nlohmann-json; no Qt, no sockets, no MuJoCo. The only layer
# that may include <sqlite3.h> (every other layer forbids BIPEDLAB_FORBID_DB).
find_package(SQLite3 REQUIRED)
add_library(bipedlab_db STATIC experiment_db.cc)
target_link_libraries(bipedlab_db PUBLIC bipedlab_core SQLite::SQLite3)
# the code version of a run: git describe of the sources at configure time
execute_process(COMMAND git describe --always --dirty
                WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                OUTPUT_VARIABLE BIPEDLAB_GIT_DESCRIBE OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET RESULT_VARIABLE git_rc)
if(NOT git_rc EQUAL 0 OR BIPEDLAB_GIT_DESCRIBE STREQUAL "")
  set(BIPEDLAB_GIT_DESCRIBE "${PROJECT_VERSION}")
endif()
set_property(SOURCE experiment_db.cc APPEND PROPERTY COMPILE_DEFINITIONS
             BIPEDLAB_CODE_VERSION="${BIPEDLAB_GIT_DESCRIBE}")
bipedlab_warnings(bipedlab_db)
bipedlab_layer(bipedlab_db DIR ${CMAKE_CURRENT_SOURCE_DIR}
  FORBID ${BIPEDLAB_FORBID_QT} ${BIPEDLAB_FORBID_NET} ${BIPEDLAB_FORBID_MUJOCO}
  USES core
  ALLOW bipedlab_core SQLite::SQLite3)
