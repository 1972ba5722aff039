// The 3D view under xvfb-run (a real GL context: Mesa's llvmpipe): MuJoCo's renderer draws the
// robot offscreen in the widget's context; the picture is not empty, changes with the pose, the
// touch contacts and the camera, and appears in a grab of the whole window.
#include <QMouseEvent>
#include <QOpenGLContext>
#include <cmath>

#include "tests/ui/util.h"
#include "ui/robot_view.h"

using namespace bipedlab;
using bipedlab::test::wait_until;

namespace {
// share of pixels where two pictures differ clearly
double changed(const QImage& a, const QImage& b) {
  if (a.size() != b.size() || a.isNull()) return 1.0;
  const QImage x = a.convertToFormat(QImage::Format_RGB888),
               y = b.convertToFormat(QImage::Format_RGB888);
  long n = 0;
  for (int r = 0; r < x.height(); ++r) {
    const uchar* p = x.constScanLine(r);
    const uchar* q = y.constScanLine(r);
    for (int c = 0; c < 3 * x.width(); c += 3)
      n += std::abs(p[c] - q[c]) + std::abs(p[c + 1] - q[c + 1]) + std::abs(p[c + 2] - q[c + 2]) >
           60;
  }
  return static_cast<double>(n) / (x.width() * x.height());
}
// pixels of a colour class
long count(const QImage& img, bool (*pred)(int, int, int)) {
  const QImage x = img.convertToFormat(QImage::Format_RGB888);
  long n = 0;
  for (int r = 0; r < x.height(); ++r) {
    const uchar* p = x.constScanLine(r);
    for (int c = 0; c < 3 * x.width(); c += 3) n += pred(p[c], p[c + 1], p[c + 2]);
  }
  return n;
}
bool dark(int r, int g, int b) { return r < 60 && g < 60 && b < 70; }      // the servos
bool green(int r, int g, int b) { return g > 150 && r < 120 && b < 140; }  // touching soles
// distinct colours: a rendered scene has many, an empty buffer one
int colours(const QImage& img) {
  QSet<QRgb> s;
  for (int y = 0; y < img.height(); y += 2)
    for (int x = 0; x < img.width(); x += 2) s.insert(img.pixel(x, y));
  return s.size();
}
}  // namespace

class GlTests : public QObject {
  Q_OBJECT

 private slots:
  void initTestCase() {
    QCoreApplication::setOrganizationName("BipedLab");
    QCoreApplication::setApplicationName("bipedlab-test");
    QOpenGLContext ctx;
    QVERIFY2(ctx.create(), "no GL context: run under xvfb-run");
  }

  // non-empty, and the pose changes the picture
  void viewRendersPose() {
    const RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
    ui::RobotView v(robot);
    v.resize(640, 480);
    v.show();
    QVERIFY(QTest::qWaitForWindowExposed(&v));
    v.scene().pose(JointVector::Zero());
    v.update();
    QVERIFY(wait_until([&] { return v.frames() > 0; }, 20));
    QVERIFY2(v.gl_ok(), qPrintable(v.gl_error()));
    qInfo("renderer: %s", qPrintable(v.renderer()));
    const QImage a = v.image();
    QVERIFY(a.width() >= 600 && a.height() >= 400);
    QVERIFY(colours(a) > 200);
    const long servos = count(a, dark);
    qInfo("servo pixels: %ld of %d", servos, a.width() * a.height());
    QVERIFY(servos > 2000);
    // bend the knees, swing the arms
    JointVector q = JointVector::Zero();
    q[kLShoulderPitch] = q[kRShoulderPitch] = -1.2;
    q[kLHipPitch] = q[kRHipPitch] = -0.6;
    q[kLKnee] = q[kRKnee] = 1.2;
    q[kLAnklePitch] = q[kRAnklePitch] = -0.6;
    const long f0 = v.frames();
    v.scene().pose(q);
    v.update();
    QVERIFY(wait_until([&] { return v.frames() > f0; }, 10));
    const QImage b = v.image();
    const double ch = changed(a, b);
    qInfo("pose change: %.1f %% of the pixels", 100 * ch);
    QVERIFY(ch > 0.01);
    // the same pose again: the same picture (deterministic)
    const long f1 = v.frames();
    v.scene().pose(JointVector::Zero());
    v.update();
    QVERIFY(wait_until([&] { return v.frames() > f1; }, 10));
    QVERIFY(changed(a, v.image()) < 0.001);
    // grabFramebuffer gives the widget's picture (the GL view appears in grabs)
    const QImage g = v.grabFramebuffer();
    qInfo("grabbed %dx%d, %d colours", g.width(), g.height(), colours(g));
    QVERIFY(colours(g) > 200);
  }

  // touching soles are drawn green; the ghost adds the truth's pose; the mouse moves the camera
  void contactsGhostCamera() {
    const RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
    ui::RobotView v(robot);
    v.resize(640, 480);
    v.show();
    QVERIFY(QTest::qWaitForWindowExposed(&v));
    wire::StateFrame f;
    for (int i = 0; i < kNumJoints; ++i) f.add_servos()->set_angle_rad(0.0);
    auto render = [&](const wire::StateFrame& fr) {
      const long n = v.frames();
      v.show_frame(fr);
      wait_until([&] { return v.frames() > n; }, 10);
      return v.image();
    };
    const QImage none = render(f);
    f.set_touch_left(true);
    f.set_touch_right(true);
    const QImage both = render(f);
    qInfo("green pixels: %ld without touch, %ld with", count(none, green), count(both, green));
    QVERIFY(count(none, green) < 50);
    QVERIFY(count(both, green) > 500);
    QCOMPARE(v.scene().support(), -1);
    f.set_touch_right(false);
    render(f);
    QCOMPARE(v.scene().support(), 0);
    // the ghost: a tilted truth drawn over the upright robot
    auto* t = f.mutable_truth();
    const double a = 0.3;  // rad about x
    t->add_base_quat(std::cos(a / 2));
    t->add_base_quat(std::sin(a / 2));
    t->add_base_quat(0);
    t->add_base_quat(0);
    t->mutable_base_pos()->set_z(0.2288);
    const QImage no_ghost = render(f);
    v.set_ghost(true);
    const QImage ghost = render(f);
    QVERIFY(v.scene().ghost_valid());
    qInfo("ghost: %.1f %% of the pixels", 100 * changed(no_ghost, ghost));
    QVERIFY(changed(no_ghost, ghost) > 0.005);
    // an estimated gravity tilts the drawn robot
    v.set_ghost(false);
    f.mutable_estimate()->set_valid(true);
    f.mutable_estimate()->mutable_gravity()->set_y(-9.81 * std::sin(0.3));
    f.mutable_estimate()->mutable_gravity()->set_z(-9.81 * std::cos(0.3));
    const QImage tilted = render(f);
    QVERIFY(v.scene().oriented());
    QVERIFY(changed(no_ghost, tilted) > 0.01);
    // orbit with the mouse
    const long n = v.frames();
    QTest::mousePress(&v, Qt::LeftButton, Qt::NoModifier, QPoint(300, 240));
    for (int x = 320; x <= 420; x += 20) {  // a drag (QTest::mouseMove moves the cursor only)
      QMouseEvent mv(QEvent::MouseMove, QPointF(x, 240), Qt::NoButton, Qt::LeftButton,
                     Qt::NoModifier);
      QApplication::sendEvent(&v, &mv);
    }
    QTest::mouseRelease(&v, Qt::LeftButton, Qt::NoModifier, QPoint(420, 240));
    QVERIFY(wait_until([&] { return v.frames() > n; }, 10));
    QTest::qWait(200);
    QVERIFY(changed(tilted, v.image()) > 0.02);
  }

  // the whole window on the walking sim: the 3D view follows the joints and shows in a grab
  void windowWalking() {
    auto w = test::controller_window(true);
    QVERIFY(w->view() != nullptr);
    QVERIFY(w->session()->controller());
    w->send_mode(wire::MODE_GAIT);
    QVERIFY(wait_until([&] { return w->latest().mode() == wire::MODE_GAIT; }, 10));
    QVERIFY(wait_until([&] { return w->view()->frames() > 10; }, 20));
    QTest::qWait(2500);  // into the gait
    const QImage a = w->view()->image();
    QTest::qWait(700);  // a quarter of a cycle later
    const QImage b = w->view()->image();
    qInfo("walking: %.1f %% of the pixels changed; %.1f fps", 100 * changed(a, b),
          w->view()->fps());
    QVERIFY(changed(a, b) > 0.002);
    // the grab of the window holds the GL picture where the view is
    const QImage shot = w->grab().toImage();
    const QRect r(w->view()->mapTo(w.get(), QPoint(0, 0)), w->view()->size());
    const QImage part = shot.copy(r);
    QVERIFY(colours(part) > 200);
    QVERIFY(count(part, dark) > 1000);
  }
};

QTEST_MAIN(GlTests)
#include "test_ui_gl.moc"
