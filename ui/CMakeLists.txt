# bipedlab_ui: the Qt widgets of the desktop app — the main window and its controllers
# (connection, modes, sim controls, recording, replay, state views, status bar), servo table,
# plots (QCustomPlot), the 3D view (QOpenGLWidget + MuJoCo's renderer), the connection session,
# and the session log's recording and replay (bipedlab_rec).
# Only ui/ and app/ may use Qt (the other layers forbid its headers); ui/ uses jobs/ and below,
# never app/.
find_package(Qt5 5.15 REQUIRED COMPONENTS Widgets PrintSupport)
find_package(QCustomPlot REQUIRED)

add_library(bipedlab_ui STATIC
  connection_controller.cc
  evaluation_panel.cc
  experiment_panel.cc
  feed.cc
  gait_editor.cc
  gui.cc
  identify_panel.cc
  main_window.cc
  mode_controller.cc
  operator_prompt.cc
  plot_panel.cc
  plot_png.cc
  policy_walker.cc
  recording.cc
  recording_controller.cc
  replay_controller.cc
  replay_log.cc
  replay_panel.cc
  robot_scene.cc
  robot_view.cc
  servo_table.cc
  session.cc
  sim_controls.cc
  state_views.cc
  status_bar_controller.cc
)
set_target_properties(bipedlab_ui PROPERTIES AUTOMOC ON)
# Qt's and QCustomPlot's headers come in as system headers (imported targets, /usr/include)
target_link_libraries(bipedlab_ui PUBLIC bipedlab_jobs bipedlab_net bipedlab_sim bipedlab_rec
                      Qt5::Widgets QCustomPlot::QCustomPlot)
bipedlab_warnings(bipedlab_ui)
bipedlab_layer(bipedlab_ui DIR ${CMAKE_CURRENT_SOURCE_DIR}
  FORBID ${BIPEDLAB_FORBID_DB}
  USES core learn sim net rec jobs
  ALLOW bipedlab_jobs bipedlab_net bipedlab_sim bipedlab_rec Qt5::Widgets QCustomPlot::QCustomPlot)
