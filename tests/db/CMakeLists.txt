# the experiment database (db/): round trips, damaged files, the replay database's
# serialization and the Learner's checkpoint state
bipedlab_test(test_db
  SOURCES test_db.cc
  LIBS bipedlab_db bipedlab_learning LABELS unit)
# SIGKILL during a tiny experiment (the bipedlab binary as a child), then --resume
bipedlab_test(test_db_resume
  SOURCES test_resume.cc
  LIBS bipedlab_db LABELS integration TIMEOUT 300)
add_dependencies(test_db_resume bipedlab)
