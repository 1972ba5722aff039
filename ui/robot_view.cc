#include "ui/robot_view.h"

#include <QMouseEvent>
#include <QOpenGLContext>
#include <QOpenGLExtraFunctions>
#include <QOpenGLFunctions_2_1>
#include <QOpenGLPaintDevice>
#include <QPainter>
#include <QWheelEvent>
#include <cstdlib>
#include <cstring>

namespace bipedlab::ui {

RobotView::RobotView(const RobotDescription& robot, QWidget* parent)
    : QOpenGLWidget(parent), scene_(robot) {
  mjv_defaultCamera(&cam_);
  mjv_defaultOption(&opt_);
  mjv_defaultScene(&scn_);
  mjr_defaultContext(&con_);
  reset_camera();
  setMinimumSize(200, 200);
  setToolTip("drag: orbit · right-drag: pan · wheel: zoom · double-click: reset view");
  // the shadow map: 1024² is plenty for this scene
  scene_.mutable_model()->vis.quality.shadowsize = 1024;
}

RobotView::~RobotView() { free_gl(); }

void RobotView::free_gl() {
  if (!made_) return;
  makeCurrent();
  mjr_freeContext(&con_);
  mjv_freeScene(&scn_);
  doneCurrent();
  made_ = false;
}

void RobotView::reset_camera() {
  cam_.type = mjCAMERA_FREE;
  cam_.lookat[0] = 0.0;
  cam_.lookat[1] = 0.0;
  cam_.lookat[2] = 0.16;
  cam_.distance = 0.8;
  cam_.azimuth = 210;  // from the front left
  cam_.elevation = -15;
  update();
}

void RobotView::initializeGL() {
  initializeOpenGLFunctions();
  free_gl();
  // a software renderer (Mesa's llvmpipe under xvfb) halves its frame rate with multisampling
  const auto* gl_renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  renderer_ = gl_renderer ? gl_renderer : "?";
  const bool software = renderer_.contains("llvmpipe") || renderer_.contains("softpipe") ||
                        renderer_.contains("Software");
  mjVisual& vis = scene_.mutable_model()->vis;
  vis.quality.offsamples = software ? 0 : 4;
  // knobs for benchmarks: BIPEDLAB_VIEW_SAMPLES (multisamples), BIPEDLAB_VIEW_SHADOW (map size,
  // 0 = no shadows)
  if (const char* e = std::getenv("BIPEDLAB_VIEW_SAMPLES")) vis.quality.offsamples = std::atoi(e);
  if (const char* e = std::getenv("BIPEDLAB_VIEW_SHADOW")) vis.quality.shadowsize = std::atoi(e);
  mjv_makeScene(scene_.model(), &scn_, 2000);
  mjr_makeContext(scene_.model(), &con_, mjFONTSCALE_50);
  if (scene_.model()->vis.quality.shadowsize == 0) scn_.flags[mjRND_SHADOW] = 0;
  made_ = true;
  // the sky is drawn with the fixed-function pipeline MuJoCo's renderer needs anyway
  const bool legacy = context()->versionFunctions<QOpenGLFunctions_2_1>() != nullptr;
  gl_ok_ = con_.offFBO != 0 && legacy;
  if (!gl_ok_)
    gl_error_ = legacy ? "MuJoCo could not make its offscreen buffer in this GL context"
                       : "this GL context has no fixed-function pipeline (OpenGL 2.1)";
  // the widget's context is not ours to keep current
  glBindFramebuffer(GL_FRAMEBUFFER, defaultFramebufferObject());
}

void RobotView::show_frame(const wire::StateFrame& f) {
  scene_.pose(f);
  update();
}

void RobotView::set_ghost(bool on) {
  ghost_ = on;
  update();
}

void RobotView::set_stale(bool stale) {
  if (stale == stale_) return;
  stale_ = stale;
  update();
}

void RobotView::decorate() {
  const mjModel* m = scene_.model();
  const int n0 = scn_.ngeom;
  const int sole[2] = {scene_.map().sole_geom(Side::kLeft), scene_.map().sole_geom(Side::kRight)};
  for (int i = 0; i < n0; ++i) {
    mjvGeom& g = scn_.geoms[i];
    if (g.objtype != mjOBJ_GEOM) continue;
    for (int s = 0; s < 2; ++s) {
      if (g.objid != sole[s] || !scene_.touch()[static_cast<std::size_t>(s)]) continue;
      // a touching sole is green
      g.rgba[0] = 0.2f;
      g.rgba[1] = 0.85f;
      g.rgba[2] = 0.3f;
      g.emission = 0.4f;
    }
  }
  // the support foot: a yellow disc on the floor under it
  if (scene_.support() >= 0 && scn_.ngeom < scn_.maxgeom) {
    const int site = scene_.map().sole_site(scene_.support() == 0 ? Side::kLeft : Side::kRight);
    const mjtNum* p = scene_.data()->site_xpos + 3 * site;
    const mjtNum size[3] = {0.065, 0.0012, 0.0};  // geom sizes: radius, half-height
    const mjtNum pos[3] = {p[0], p[1], 0.0013};
    const mjtNum mat[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    const float rgba[4] = {1.0f, 0.8f, 0.1f, 0.55f};
    mjv_initGeom(scn_.geoms + scn_.ngeom, mjGEOM_CYLINDER, size, pos, mat, rgba);
    scn_.geoms[scn_.ngeom].category = mjCAT_DECOR;
    ++scn_.ngeom;
  }
  // the ghost: the robot at the true orientation, translucent
  if (ghost_ && scene_.ghost_valid()) {
    const int g0 = scn_.ngeom;
    mjv_addGeoms(m, scene_.ghost(), &opt_, nullptr, mjCAT_DYNAMIC, &scn_);
    for (int i = g0; i < scn_.ngeom; ++i) {
      mjvGeom& g = scn_.geoms[i];
      g.rgba[0] = 0.55f;
      g.rgba[1] = 0.75f;
      g.rgba[2] = 1.0f;
      g.rgba[3] = 0.3f;
      g.emission = 0.3f;
      g.reflectance = 0.0f;
    }
  }
}

void RobotView::paintGL() {
  const auto t_start = std::chrono::steady_clock::now();
  struct Timer {  // adds this paint's wall time to paint_ms_
    std::chrono::steady_clock::time_point t0;
    double& acc;
    ~Timer() {
      acc +=
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    }
  } timer{t_start, paint_ms_};
  if (!gl_ok_) {
    QPainter painter(this);
    painter.fillRect(rect(), QColor(40, 40, 40));
    painter.setPen(Qt::white);
    painter.drawText(rect(), Qt::AlignCenter | Qt::TextWordWrap, "3D view: " + gl_error_);
    return;
  }
  const qreal dpr = devicePixelRatioF();
  // the offscreen buffer's size bounds the picture (scaled up beyond it)
  const int w = std::min(static_cast<int>(width() * dpr), con_.offWidth);
  const int h = std::min(static_cast<int>(height() * dpr), con_.offHeight);
  if (w < 4 || h < 4) return;
  mjv_updateScene(scene_.model(), scene_.data(), &opt_, nullptr, &cam_, mjCAT_ALL, &scn_);
  decorate();
  const mjrRect vp = {0, 0, w, h};
  mjr_setBuffer(mjFB_OFFSCREEN, &con_);
  mjr_render(vp, &scn_, &con_);
  draw_sky(w, h);
  present(vp);
  last_vp_ = vp;
  ++frames_;
  ++fps_frames_;
  const auto now = std::chrono::steady_clock::now();
  const double el = std::chrono::duration<double>(now - fps_t0_).count();
  if (el >= 1.0) {
    fps_ = static_cast<double>(fps_frames_) / el;
    fps_frames_ = 0;
    fps_t0_ = now;
  }

  // the overlay, painted into this framebuffer (a QPainter on the widget itself would be
  // redirected away from it while the window is grabbed)
  QOpenGLPaintDevice dev(QSize(static_cast<int>(width() * dpr), static_cast<int>(height() * dpr)));
  dev.setDevicePixelRatio(dpr);
  QPainter painter(&dev);
  QFont f = font();
  f.setPointSizeF(f.pointSizeF() * 0.9);
  painter.setFont(f);
  const char* sup[] = {"left", "right"};
  QString lines = QString("orientation: %1\nsupport: %2")
                      .arg(scene_.oriented() ? "estimated gravity" : "upright (no estimate)")
                      .arg(scene_.support() >= 0                    ? sup[scene_.support()]
                           : scene_.touch()[0] && scene_.touch()[1] ? "both feet"
                                                                    : "none");
  if (ghost_) lines += scene_.ghost_valid() ? "\nghost: ground truth" : "\nghost: no ground truth";
  const QRect box =
      painter.boundingRect(rect().adjusted(10, 8, -10, -8), Qt::AlignLeft | Qt::AlignTop, lines);
  painter.fillRect(box.adjusted(-5, -3, 5, 3), QColor(255, 255, 255, 170));
  painter.setPen(QColor(30, 30, 30));
  painter.drawText(box, Qt::AlignLeft | Qt::AlignTop, lines);
  if (stale_) {
    QRect banner(rect().right() - 150, 8, 142, 26);
    painter.fillRect(banner, QColor(200, 40, 40, 220));
    painter.setPen(Qt::white);
    painter.drawText(banner, Qt::AlignCenter, "STALE: no frames");
  }
}

// where nothing was drawn (the depth still 1, the far plane) the sky: a vertical gradient, as a
// quad on the far plane behind the depth test
void RobotView::draw_sky(int w, int h) {
  auto* gl = context()->versionFunctions<QOpenGLFunctions_2_1>();
  gl->glPushAttrib(GL_ALL_ATTRIB_BITS);
  gl->glViewport(0, 0, w, h);
  gl->glUseProgram(0);
  for (GLenum cap : {GL_LIGHTING, GL_TEXTURE_2D, GL_BLEND, GL_CULL_FACE, GL_FOG, GL_STENCIL_TEST,
                     GL_SCISSOR_TEST, GL_ALPHA_TEST, GL_COLOR_MATERIAL})
    gl->glDisable(cap);
  gl->glEnable(GL_DEPTH_TEST);
  gl->glDepthFunc(GL_LEQUAL);
  gl->glDepthMask(GL_FALSE);
  gl->glMatrixMode(GL_PROJECTION);
  gl->glPushMatrix();
  gl->glLoadIdentity();
  gl->glMatrixMode(GL_MODELVIEW);
  gl->glPushMatrix();
  gl->glLoadIdentity();
  gl->glBegin(GL_QUADS);
  gl->glColor3ub(235, 240, 245);  // bottom
  gl->glVertex3f(-1.0f, -1.0f, 1.0f);
  gl->glVertex3f(1.0f, -1.0f, 1.0f);
  gl->glColor3ub(165, 190, 220);  // top
  gl->glVertex3f(1.0f, 1.0f, 1.0f);
  gl->glVertex3f(-1.0f, 1.0f, 1.0f);
  gl->glEnd();
  gl->glPopMatrix();
  gl->glMatrixMode(GL_PROJECTION);
  gl->glPopMatrix();
  gl->glPopAttrib();
}

// the offscreen picture into the widget's framebuffer, filling it (scaled up past the offscreen
// buffer's size); a multisampled buffer is resolved first, at its own size
void RobotView::present(const mjrRect& vp) {
  QOpenGLExtraFunctions* gl = context()->extraFunctions();
  GLuint src = con_.offFBO;
  if (con_.offSamples > 0) {
    gl->glBindFramebuffer(GL_READ_FRAMEBUFFER, con_.offFBO);
    gl->glBindFramebuffer(GL_DRAW_FRAMEBUFFER, con_.offFBO_r);
    gl->glBlitFramebuffer(0, 0, vp.width, vp.height, 0, 0, vp.width, vp.height, GL_COLOR_BUFFER_BIT,
                          GL_NEAREST);
    src = con_.offFBO_r;
  }
  const qreal dpr = devicePixelRatioF();
  const int W = static_cast<int>(width() * dpr), H = static_cast<int>(height() * dpr);
  gl->glBindFramebuffer(GL_READ_FRAMEBUFFER, src);
  gl->glBindFramebuffer(GL_DRAW_FRAMEBUFFER, defaultFramebufferObject());
  gl->glDisable(GL_SCISSOR_TEST);
  gl->glBlitFramebuffer(0, 0, vp.width, vp.height, 0, 0, W, H, GL_COLOR_BUFFER_BIT,
                        vp.width == W && vp.height == H ? GL_NEAREST : GL_LINEAR);
  // back to the widget's own framebuffer (MuJoCo's "window" would be 0), in the state the
  // overlay's QPainter expects: MuJoCo leaves its depth test, culling and textures on, and an
  // unpack alignment of 1 that garbles the glyphs QPainter uploads
  gl->glBindFramebuffer(GL_FRAMEBUFFER, defaultFramebufferObject());
  gl->glViewport(0, 0, W, H);
  for (GLenum cap : {GL_DEPTH_TEST, GL_BLEND, GL_CULL_FACE, GL_STENCIL_TEST}) gl->glDisable(cap);
  gl->glActiveTexture(GL_TEXTURE0);
  gl->glBindTexture(GL_TEXTURE_2D, 0);
  gl->glUseProgram(0);
  gl->glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  // opaque: the translucent geoms left alpha below 1, where the window would show through
  gl->glColorMask(GL_FALSE, GL_FALSE, GL_FALSE, GL_TRUE);
  gl->glClearColor(0.0f, 0.0f, 0.0f, 1.0f);
  gl->glClear(GL_COLOR_BUFFER_BIT);
  gl->glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
}

QImage RobotView::image() {
  if (!gl_ok_ || last_vp_.width < 4 || last_vp_.height < 4) return QImage();
  makeCurrent();
  const int w = last_vp_.width, h = last_vp_.height;
  QImage out(w, h, QImage::Format_RGB888);
  std::vector<unsigned char> rgb(3 * static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  mjr_setBuffer(mjFB_OFFSCREEN, &con_);
  context()->functions()->glPixelStorei(GL_PACK_ALIGNMENT, 1);  // rows of 3·w bytes, no padding
  mjr_readPixels(rgb.data(), nullptr, last_vp_, &con_);
  context()->functions()->glBindFramebuffer(GL_FRAMEBUFFER, defaultFramebufferObject());
  doneCurrent();
  // GL rows run bottom-up
  for (int y = 0; y < h; ++y)
    std::memcpy(out.scanLine(h - 1 - y), rgb.data() + 3 * static_cast<std::size_t>(w) * y,
                3 * static_cast<std::size_t>(w));
  return out;
}

void RobotView::mousePressEvent(QMouseEvent* e) {
  last_ = e->pos();
  button_ = e->button();
}

void RobotView::mouseReleaseEvent(QMouseEvent*) { button_ = Qt::NoButton; }

void RobotView::mouseDoubleClickEvent(QMouseEvent*) { reset_camera(); }

void RobotView::mouseMoveEvent(QMouseEvent* e) {
  if (button_ == Qt::NoButton) return;
  const QPoint d = e->pos() - last_;
  last_ = e->pos();
  const double hgt = std::max(1, height());
  int action = mjMOUSE_ROTATE_V;
  if (button_ == Qt::RightButton) action = mjMOUSE_MOVE_V;
  if (button_ == Qt::MiddleButton) action = mjMOUSE_ZOOM;
  mjv_moveCamera(scene_.model(), action, d.x() / hgt, d.y() / hgt, &scn_, &cam_);
  update();
}

void RobotView::wheelEvent(QWheelEvent* e) {
  const double steps = e->angleDelta().y() / 120.0;
  mjv_moveCamera(scene_.model(), mjMOUSE_ZOOM, 0.0, -0.05 * steps, &scn_, &cam_);
  update();
}

}  // namespace bipedlab::ui
