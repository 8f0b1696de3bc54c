// The 3D views in a real browser: headless Chromium draws every geometry's
// WebGL view of report.html without script errors, and a screenshot of the
// view alone shows the deviation colour scale (blue, green, yellow and red
// points); it draws plan.html's meshes and points (the same WebGL helpers)
// in the meshes' colours.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>

#include "atc/common/file_io.h"
#include "atc/datasets/plan.h"
#include "atc/reports/plan_view.h"
#include "atc/reports/report.h"

#include "synthetic_results.h"
#include <png.h>

namespace atc::reports {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

int Shell(const std::string& command) {
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Counts of pixels near each of the scale's four colours and of all pixels
// that are neither white nor grey.
struct Colours {
  int blue = 0, green = 0, yellow = 0, red = 0, coloured = 0, width = 0, height = 0;
};

Colours Count(const fs::path& path) {
  png_image png{};
  png.version = PNG_IMAGE_VERSION;
  Colours c;
  if (!png_image_begin_read_from_file(&png, path.c_str())) {
    ADD_FAILURE() << path << ": " << png.message;
    return c;
  }
  png.format = PNG_FORMAT_RGB;
  std::vector<unsigned char> rgb(PNG_IMAGE_SIZE(png));
  if (!png_image_finish_read(&png, nullptr, rgb.data(), 0, nullptr)) {
    ADD_FAILURE() << path << ": " << png.message;
    png_image_free(&png);
    return c;
  }
  c.width = static_cast<int>(png.width);
  c.height = static_cast<int>(png.height);
  for (std::size_t i = 0; i + 2 < rgb.size(); i += 3) {
    const int r = rgb[i], g = rgb[i + 1], b = rgb[i + 2];
    if (std::max({r, g, b}) - std::min({r, g, b}) > 60) ++c.coloured;
    c.blue += b > 150 && r < 90 && g < 150;
    c.green += g > 150 && r < 150 && b < 90;
    c.yellow += r > 150 && g > 150 && b < 90;
    c.red += r > 150 && g < 90 && b < 90;
  }
  return c;
}

class SurfaceViewChromiumTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (Shell("chromium --version > /dev/null 2>&1") != 0) {
      GTEST_SKIP() << "chromium cannot run here (install the Debian package chromium)";
    }
    dir_ = testing::MakeTempDir("atc-surface-view-test");
    testing::WriteSyntheticRun(dir_ / "run", {.seed = 5, .trials = 2});
    GenerateReport(dir_ / "run");
  }
  void TearDown() override {
    if (!dir_.empty()) fs::remove_all(dir_);
  }
  std::string Chromium(const fs::path& html, const std::string& flags, const std::string& tag) {
    const fs::path out = dir_ / (tag + ".stdout"), err = dir_ / (tag + ".stderr");
    const std::string command =
        "timeout 180 chromium --headless --no-sandbox --disable-gpu --disable-quic "
        "--no-first-run --disable-background-networking --disable-component-update "
        "--disable-sync --user-data-dir=" +
        (dir_ / ("profile-" + tag)).string() + " --enable-logging=stderr --v=0 " + flags +
        " file://" + html.string() + " > " + out.string() + " 2> " + err.string();
    EXPECT_EQ(Shell(command), 0) << command;
    stderr_ = ReadFileToString(err);
    return ReadFileToString(out);
  }
  fs::path dir_;
  std::string stderr_;
};

TEST_F(SurfaceViewChromiumTest, DrawsEveryGeometryWithoutErrors) {
  std::string html = ReadFileToString(dir_ / "run" / "report.html");
  ASSERT_THAT(html, HasSubstr("<h2 id=\"surfaces\">3D view of the milled surfaces</h2>"));
  // Records script errors; on load, what each canvas drew.
  const std::string probe = R"(<script>
window.__e = [];
window.addEventListener('error', function (e) { window.__e.push(e.message); }, true);
window.addEventListener('load', function () {
  var d = document.createElement('div'); d.id = 'probe';
  var c = document.querySelectorAll('canvas'), s = [];
  for (var i = 0; i < c.length; ++i) s.push(c[i].getAttribute('data-drawn'));
  d.textContent = 'canvases=' + c.length + ' drawn=' + s.join('/') + ' errors=' + window.__e.length +
      ' [' + window.__e.join(' | ') + ']';
  document.body.appendChild(d);
});
</script>)";
  html.insert(html.find("<head>") + 6, probe);
  WriteFileAtomically(dir_ / "run" / "probe.html", html);
  const std::string dom =
      Chromium(dir_ / "run" / "probe.html", "--virtual-time-budget=15000 --dump-dom", "dom");
  const auto at = dom.find("<div id=\"probe\">");
  ASSERT_NE(at, std::string::npos) << dom.substr(0, 2000);
  const std::string p = dom.substr(at, dom.find("</div>", at) - at);
  EXPECT_THAT(p, HasSubstr("canvases=2 "));
  EXPECT_THAT(p, HasSubstr(" errors=0 ")) << p;
  // Both views drew points (the synthetic trials have 1200..3500 points).
  int a = 0, b = 0;
  ASSERT_EQ(std::sscanf(p.c_str() + p.find("drawn=") + 6, "%d/%d", &a, &b), 2) << p;
  EXPECT_GE(a, 1200);
  EXPECT_GE(b, 1200);
  EXPECT_THAT(stderr_, ::testing::Not(HasSubstr("Uncaught")));
}

TEST_F(SurfaceViewChromiumTest, ScreenshotShowsTheDeviationColourMap) {
  // Only the 3D view's canvases, without the colour bar: every coloured
  // pixel of the shot is a drawn point.
  std::string html = ReadFileToString(dir_ / "run" / "report.html");
  html.insert(html.find("<head>") + 6,
              "<style>body > :not(figure.surface-view){display:none !important}"
              "figure.surface-view > :not(canvas){display:none !important}</style>");
  WriteFileAtomically(dir_ / "run" / "view.html", html);
  const fs::path shot = dir_ / "view.png";
  Chromium(dir_ / "run" / "view.html",
           "--virtual-time-budget=15000 --screenshot=" + shot.string() + " --window-size=1000,1400",
           "shot");
  ASSERT_TRUE(fs::is_regular_file(shot)) << stderr_;
  const Colours c = Count(shot);
  EXPECT_EQ(c.width, 1000);
  const double n = static_cast<double>(c.width) * c.height;
  EXPECT_GT(c.coloured / n, 0.02) << "too few drawn points";
  // Gaussian deviations over +-the 99th percentile: all four colours show.
  EXPECT_GT(c.blue, 50);
  EXPECT_GT(c.green, 50);
  EXPECT_GT(c.yellow, 50);
  EXPECT_GT(c.red, 50);
}

// The shipped recorded-surface example's plan.html, with the probe of the
// report's test: one canvas drawing every triangle and point, no errors; a
// screenshot shows the constraint (red) and the cad (blue) mesh.
TEST(PlanViewChromiumTest, DrawsTheMeshesAndPointsInTheirColours) {
  if (Shell("chromium --version > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "chromium cannot run here (install the Debian package chromium)";
  }
  const fs::path dir = testing::MakeTempDir("atc-plan-view-test");
  const datasets::Plan plan = datasets::LoadPlan("datasets/plans/examples/recorded_head.json");
  std::size_t expected = 0;
  for (const auto& m : plan.meshes) expected += m.mesh.faces.size();
  for (const auto& f : plan.fits) expected += f.points_mm.size();
  std::string html = PlanViewHtml(plan, "recorded_head.json");
  const std::string probe = R"(<script>
window.__e = [];
window.addEventListener('error', function (e) { window.__e.push(e.message); }, true);
window.addEventListener('load', function () {
  var d = document.createElement('div'); d.id = 'probe';
  var c = document.querySelectorAll('canvas');
  d.textContent = 'canvases=' + c.length + ' drawn=' + c[0].getAttribute('data-drawn') +
      ' errors=' + window.__e.length + ' [' + window.__e.join(' | ') + ']';
  document.body.appendChild(d);
});
</script>)";
  WriteFileAtomically(dir / "probe.html", std::string(html).insert(html.find("<head>") + 6, probe));
  const auto run = [&](const std::string& page, const std::string& flags) {
    const std::string command =
        "timeout 180 chromium --headless --no-sandbox --disable-gpu --disable-quic "
        "--no-first-run --disable-background-networking --disable-component-update "
        "--disable-sync --user-data-dir=" +
        (dir / "profile").string() + " --virtual-time-budget=15000 " + flags + " file://" +
        (dir / page).string() + " > " + (dir / "out").string() + " 2> " + (dir / "err").string();
    EXPECT_EQ(Shell(command), 0) << command;
    return ReadFileToString(dir / "out");
  };
  const std::string dom = run("probe.html", "--dump-dom");
  const auto at = dom.find("<div id=\"probe\">");
  ASSERT_NE(at, std::string::npos) << dom.substr(0, 2000);
  const std::string p = dom.substr(at, dom.find("</div>", at) - at);
  EXPECT_THAT(p, HasSubstr("canvases=1 drawn=" + std::to_string(expected) + " errors=0 ")) << p;
  // The canvas alone.
  html.insert(html.find("<head>") + 6,
              "<style>body > :not(canvas){display:none !important}</style>");
  WriteFileAtomically(dir / "view.html", html);
  run("view.html", "--screenshot=" + (dir / "view.png").string() + " --window-size=1000,700");
  const Colours c = Count(dir / "view.png");
  EXPECT_GT(c.red, 500);
  EXPECT_GT(c.blue, 500);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace atc::reports
