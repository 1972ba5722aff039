# the learning pipeline's jobs on the embedded simulated robot (through the client library)
bipedlab_test(test_ip_sim
  SOURCES test_ip_sim.cc
  LIBS bipedlab_app LABELS integration TIMEOUT 600)
