# learn: the learning code on top of core — networks (MLP, its trainers), the inverse-prediction
# policy, the actor-critic with experience replay and its step sizes. Plain C++17 + Eigen, like
# core: no Qt, no sockets, no MuJoCo; it uses core only.
add_library(bipedlab_learning STATIC
  acer.cc
  fall_risk.cc
  action_space.cc
  adam_kernel.cc
  experience_replay.cc
  inverse_policy.cc
  mirror.cc
  mlp.cc
  mlp_kernel.cc
  mlp_train.cc
  residual_gate.cc
  reward.cc
  rl_learner.cc
  rl_policy.cc
  steering.cc
  step_size.cc
  td3.cc
)
target_link_libraries(bipedlab_learning PUBLIC bipedlab_core)
bipedlab_warnings(bipedlab_learning)
# Adam's kernel: no fused multiply-add on its AVX paths (the same bits as the baseline), and a
# std::sqrt that vectorises
set_source_files_properties(adam_kernel.cc PROPERTIES COMPILE_OPTIONS
  "-ffp-contract=off;-fno-math-errno")
# the MLP's dense kernels: no fused multiply-add on their AVX paths (the bits of Eigen's SSE2
# product, learn/mlp_kernel.h)
set_source_files_properties(mlp_kernel.cc PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
bipedlab_layer(bipedlab_learning DIR ${CMAKE_CURRENT_SOURCE_DIR}
  FORBID ${BIPEDLAB_FORBID_QT} ${BIPEDLAB_FORBID_NET} ${BIPEDLAB_FORBID_MUJOCO} ${BIPEDLAB_FORBID_DB}
  USES core
  ALLOW bipedlab_core)
