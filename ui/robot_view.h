// robot_view: the 3D view (QOpenGLWidget). MuJoCo's renderer draws the posed RobotScene into
// its offscreen buffer in this widget's GL context (mjr_setBuffer(mjFB_OFFSCREEN)), the sky is
// drawn where nothing else was, and the buffer is blitted into the widget's framebuffer object
// on the GL side (no pixels through the CPU) — MuJoCo's window buffer is framebuffer 0, which is
// not where a QOpenGLWidget draws (docs/sim.md, "MuJoCo notes").
// Touching soles are green, the support foot gets a yellow disc, the sim's ground truth can be
// shown as a translucent ghost. Mouse: left-drag orbit, right-drag pan, wheel or middle-drag
// zoom, double-click resets the camera.
#pragma once

#include <mujoco/mujoco.h>

#include <QImage>
#include <QOpenGLFunctions>
#include <QOpenGLWidget>
#include <chrono>
#include <vector>

#include "ui/robot_scene.h"

namespace bipedlab::ui {

class RobotView : public QOpenGLWidget, protected QOpenGLFunctions {
  Q_OBJECT

 public:
  explicit RobotView(const RobotDescription& robot, QWidget* parent = nullptr);
  ~RobotView() override;

  // pose the robot from a frame and schedule a repaint
  void show_frame(const wire::StateFrame& f);
  RobotScene& scene() { return scene_; }
  void set_ghost(bool on);
  bool ghost() const { return ghost_; }
  void set_stale(bool stale);
  void reset_camera();

  // whether MuJoCo's renderer came up in this context (else gl_error() says why)
  bool gl_ok() const { return gl_ok_; }
  QString gl_error() const { return gl_error_; }
  QString renderer() const { return renderer_; }
  // the last rendered picture (top row first), without the overlay text: read back from the
  // offscreen buffer on demand
  QImage image();
  long frames() const { return frames_; }
  // frames rendered per second over the last second
  double fps() const { return fps_; }
  // wall time spent in paintGL, in total (ms)
  double paint_ms() const { return paint_ms_; }

 protected:
  void initializeGL() override;
  void paintGL() override;
  void mousePressEvent(QMouseEvent* e) override;
  void mouseMoveEvent(QMouseEvent* e) override;
  void mouseReleaseEvent(QMouseEvent* e) override;
  void mouseDoubleClickEvent(QMouseEvent* e) override;
  void wheelEvent(QWheelEvent* e) override;

 private:
  void decorate();  // touch colours, support disc, ghost
  void free_gl();
  void draw_sky(int w, int h);      // into the offscreen buffer, where the depth is still 1
  void present(const mjrRect& vp);  // the offscreen buffer blitted into the widget's

  RobotScene scene_;
  mjvCamera cam_;
  mjvOption opt_;
  mjvScene scn_;
  mjrContext con_;
  bool made_ = false, gl_ok_ = false, ghost_ = false, stale_ = false;
  QString gl_error_;
  mjrRect last_vp_ = {0, 0, 0, 0};  // the picture's part of the offscreen buffer
  QString renderer_;                // GL_RENDERER of the context
  QPoint last_;
  Qt::MouseButton button_ = Qt::NoButton;
  long frames_ = 0;
  double fps_ = 0.0, paint_ms_ = 0.0;
  long fps_frames_ = 0;
  std::chrono::steady_clock::time_point fps_t0_ = std::chrono::steady_clock::now();
};

}  // namespace bipedlab::ui
