# the experiment database (db/): round trips, damaged files, the replay database's
# serialization and the Learner's checkpoint state
# (the learning code is bipedlab_learning where core is split in two)
set(db_learning bipedlab_core)
if(TARGET bipedlab_learning)
  set(db_learning bipedlab_learning)
endif()
bipedlab_test(test_db
  SOURCES test_db.cc
  LIBS bipedlab_db ${db_learning} LABELS unit)
# SIGKILL during a tiny experiment (the bipedlab binary as a child), then --resume
bipedlab_test(test_db_resume
  SOURCES test_resume.cc
  LIBS bipedlab_db LABELS integration TIMEOUT 300)
add_dependencies(test_db_resume bipedlab)
