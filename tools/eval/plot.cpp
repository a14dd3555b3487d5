// Drawing of the evaluation figure with OpenCV primitives and Hershey fonts.
#include "tools/eval/plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <vector>

namespace headtrack::eval {
namespace {

// Colours (BGR).
const cv::Scalar kWhite(255, 255, 255);
const cv::Scalar kText(30, 30, 30);
const cv::Scalar kAxis(90, 90, 90);
const cv::Scalar kGrid(225, 225, 225);
const cv::Scalar kTruth(20, 20, 20);
const cv::Scalar kEstimate(200, 100, 0);
const cv::Scalar kRmse(40, 140, 40);
const cv::Scalar kSuspect(0, 140, 255);
const cv::Scalar kLostBand(190, 190, 255);
const cv::Scalar kMissingBand(215, 215, 215);

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

std::string fmt(double v, int decimals) {
  if (std::abs(v) < 0.5 * std::pow(10.0, -decimals)) v = 0.0;  // no "-0.00" tick labels
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

void text(cv::Mat& img, const std::string& s, cv::Point org, double scale,
          const cv::Scalar& colour = kText, int thickness = 1) {
  cv::putText(img, s, org, kFont, scale, colour, thickness, cv::LINE_AA);
}

cv::Size text_size(const std::string& s, double scale, int thickness = 1) {
  int baseline = 0;
  return cv::getTextSize(s, kFont, scale, thickness, &baseline);
}

// "Nice" tick step (1, 2 or 5 x 10^k) giving about `target` intervals over span.
double nice_step(double span, int target) {
  const double raw = span / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / mag;
  const double nice = f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10;
  return nice * mag;
}

int decimals_for(double step) {
  return std::max(0, static_cast<int>(std::ceil(-std::log10(step) - 1e-9)));
}

struct Range {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void add(double v) {
    if (!std::isfinite(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  bool valid() const { return lo <= hi; }
};

// A series with gaps: NaN breaks the line.
using Series = std::vector<double>;

struct Panel {
  cv::Rect area;  // the whole panel, including labels
  std::string title;
  std::string unit;
};

class Axes {
 public:
  // min_span: the smallest y range shown, so round-off noise (1e-7 mm on a perfect run) is not
  // magnified into a full-height signal.
  Axes(cv::Mat& img, const cv::Rect& panel, double x0, double x1, Range y, bool zero_based,
       double min_span)
      : img_(img) {
    plot_ = cv::Rect(panel.x + 88, panel.y + 34, panel.width - 88 - 22, panel.height - 34 - 52);
    x0_ = x0;
    x1_ = x1 > x0 ? x1 : x0 + 1.0;
    if (!y.valid()) y = {0, min_span};
    if (zero_based) y.lo = std::min(0.0, y.lo);
    if (y.hi - y.lo < min_span) {
      const double mid = zero_based ? 0.5 * min_span : 0.5 * (y.lo + y.hi);
      y = {mid - 0.5 * min_span, mid + 0.5 * min_span};
    }
    const double span = y.hi - y.lo;
    y0_ = zero_based && y.lo >= 0 ? 0.0 : y.lo - 0.06 * span;
    y1_ = y.hi + 0.06 * span;
  }

  int px(double x) const {
    return plot_.x + static_cast<int>(std::lround((x - x0_) / (x1_ - x0_) * plot_.width));
  }
  int py(double y) const {
    return plot_.y + plot_.height -
           static_cast<int>(std::lround((y - y0_) / (y1_ - y0_) * plot_.height));
  }
  const cv::Rect& plot() const { return plot_; }

  void frame(const std::string& title, const std::string& y_label, const std::string& x_label) {
    const double xs = nice_step(x1_ - x0_, 8);
    const double ys = nice_step(y1_ - y0_, 5);
    const int xd = decimals_for(xs), yd = decimals_for(ys);
    for (double v = std::ceil(x0_ / xs) * xs; v <= x1_ + 1e-9 * xs; v += xs) {
      const int x = px(v);
      cv::line(img_, {x, plot_.y}, {x, plot_.y + plot_.height}, kGrid, 1);
      cv::line(img_, {x, plot_.y + plot_.height}, {x, plot_.y + plot_.height + 5}, kAxis, 1);
      const std::string s = fmt(v, xd);
      const cv::Size ts = text_size(s, 0.45);
      text(img_, s, {x - ts.width / 2, plot_.y + plot_.height + 20}, 0.45);
    }
    for (double v = std::ceil(y0_ / ys) * ys; v <= y1_ + 1e-9 * ys; v += ys) {
      const int y = py(v);
      cv::line(img_, {plot_.x, y}, {plot_.x + plot_.width, y}, kGrid, 1);
      cv::line(img_, {plot_.x - 5, y}, {plot_.x, y}, kAxis, 1);
      const std::string s = fmt(v, yd);
      const cv::Size ts = text_size(s, 0.45);
      text(img_, s, {plot_.x - 9 - ts.width, y + ts.height / 2}, 0.45);
    }
    text(img_, title, {plot_.x, plot_.y - 10}, 0.6, kText, 1);
    text(img_, y_label, {plot_.x - 80, plot_.y - 10}, 0.45, kAxis);
    if (!x_label.empty()) {
      const cv::Size xs_size = text_size(x_label, 0.45);
      text(img_, x_label, {plot_.x + plot_.width - xs_size.width, plot_.y + plot_.height + 40},
           0.45, kAxis);
    }
  }

  // Grey text right-aligned above the plot area, beside the title.
  void note(const std::string& s) {
    const cv::Size ts = text_size(s, 0.45);
    text(img_, s, {plot_.x + plot_.width - ts.width, plot_.y - 10}, 0.45, kAxis);
  }

  void border() { cv::rectangle(img_, plot_, kAxis, 1); }

  void band(double x, double half_width, const cv::Scalar& colour) {
    int a = px(x - half_width), b = px(x + half_width);
    if (b <= a) b = a + 1;
    a = std::clamp(a, plot_.x, plot_.x + plot_.width);
    b = std::clamp(b, plot_.x, plot_.x + plot_.width);
    cv::rectangle(img_, cv::Point(a, plot_.y + 1), cv::Point(b, plot_.y + plot_.height - 1), colour,
                  cv::FILLED);
  }

  void line(const std::vector<double>& x, const Series& y, const cv::Scalar& colour, int thick) {
    std::vector<cv::Point> run;
    auto flush = [&] {
      if (run.size() == 1) cv::circle(img_, run[0], thick, colour, cv::FILLED, cv::LINE_AA);
      if (run.size() > 1) cv::polylines(img_, run, false, colour, thick, cv::LINE_AA);
      run.clear();
    };
    for (size_t i = 0; i < x.size(); ++i) {
      if (!std::isfinite(y[i])) {
        flush();
        continue;
      }
      run.emplace_back(px(x[i]), py(y[i]));
    }
    flush();
  }

  void dots(const std::vector<double>& x, const Series& y, const cv::Scalar& colour, int r) {
    for (size_t i = 0; i < x.size(); ++i)
      if (std::isfinite(y[i])) cv::circle(img_, {px(x[i]), py(y[i])}, r, colour, cv::FILLED);
  }

  void hline(double y, const cv::Scalar& colour, const std::string& label) {
    const int yy = py(y);
    for (int x = plot_.x; x < plot_.x + plot_.width; x += 12)
      cv::line(img_, {x, yy}, {std::min(x + 6, plot_.x + plot_.width), yy}, colour, 1);
    if (!label.empty()) {
      const cv::Size ts = text_size(label, 0.45);
      text(img_, label, {plot_.x + plot_.width - ts.width - 6, yy - 6}, 0.45, colour);
    }
  }

 private:
  cv::Mat& img_;
  cv::Rect plot_;
  double x0_ = 0, x1_ = 1, y0_ = 0, y1_ = 1;
};

}  // namespace

Result<void> render_plot(const EvalReport& r, const std::filesystem::path& path,
                         const PlotOptions& options) {
  const std::string where = "plot " + path.string() + ": ";
  if (options.width < 400 || options.height < 400)
    return make_error(where + "size must be at least 400x400");
  // An empty pose file is a valid result: it gets empty axes, not an error.
  const auto& frames = r.frames_eval;
  const double t0 = frames.empty() ? 0.0 : static_cast<double>(frames.front().t_ns);
  std::vector<double> x(frames.size());
  for (size_t i = 0; i < frames.size(); ++i)
    x[i] = (static_cast<double>(frames[i].t_ns) - t0) * 1e-9;
  // Half the median frame spacing: width of a lost/missing band.
  double half_dt = 0.01;
  if (frames.size() > 1) {
    std::vector<double> dt;
    for (size_t i = 1; i < x.size(); ++i) dt.push_back(x[i] - x[i - 1]);
    std::nth_element(dt.begin(), dt.begin() + static_cast<long>(dt.size() / 2), dt.end());
    half_dt = 0.5 * dt[dt.size() / 2];
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();

  cv::Mat img(options.height, options.width, CV_8UC3, kWhite);

  // Header: title, summary and legend.
  const std::string title = options.title.empty() ? "headtrack-eval" : options.title;
  text(img, title, {20, 30}, 0.75, kText, 2);
  char summary[256];
  std::snprintf(summary, sizeof summary,
                "frames %d, tracked %.1f %% (suspect %.1f %%), lost %d, missing %d   |   RMSE "
                "global %s mm, mean +/- SD %s +/- %s mm, p95 %s, max %s mm",
                r.frames, 100.0 * r.tracked_fraction, 100.0 * r.suspect_fraction, r.lost, r.missing,
                r.rmse_global_mm ? fmt(*r.rmse_global_mm, 3).c_str() : "n/a",
                r.rmse_mm.mean ? fmt(*r.rmse_mm.mean, 3).c_str() : "n/a",
                r.rmse_mm.sd ? fmt(*r.rmse_mm.sd, 3).c_str() : "n/a",
                r.rmse_mm.p95 ? fmt(*r.rmse_mm.p95, 3).c_str() : "n/a",
                r.rmse_mm.max ? fmt(*r.rmse_mm.max, 3).c_str() : "n/a");
  text(img, summary, {20, 58}, 0.5);
  {
    // Legend, right-aligned: measure first, then draw.
    const char* names[] = {"ground truth", "estimate", "suspect", "lost", "missing"};
    int total = 0;
    for (const char* n : names) total += 34 + text_size(n, 0.5).width + 22;
    int lx = options.width - 20 - total + 22;
    const int ly = 26;
    auto entry = [&](const std::string& name, auto draw) {
      draw(lx, ly);
      text(img, name, {lx + 34, ly + 5}, 0.5);
      lx += 34 + text_size(name, 0.5).width + 22;
    };
    entry(names[0], [&](int ex, int ey) {
      cv::line(img, {ex, ey}, {ex + 26, ey}, kTruth, 2, cv::LINE_AA);
    });
    entry(names[1], [&](int ex, int ey) {
      cv::line(img, {ex, ey}, {ex + 26, ey}, kEstimate, 2, cv::LINE_AA);
    });
    entry(names[2], [&](int ex, int ey) {
      cv::circle(img, {ex + 13, ey}, 4, kSuspect, cv::FILLED);
    });
    entry(names[3], [&](int ex, int ey) {
      cv::rectangle(img, cv::Point(ex + 4, ey - 8), cv::Point(ex + 22, ey + 8), kLostBand,
                    cv::FILLED);
    });
    entry(names[4], [&](int ex, int ey) {
      cv::rectangle(img, cv::Point(ex + 4, ey - 8), cv::Point(ex + 22, ey + 8), kMissingBand,
                    cv::FILLED);
    });
  }

  const int header = 74;
  const int rows = 4;
  const int row_h = (options.height - header - 8) / rows;
  const int col_w = options.width / 2;
  const double x1 = !x.empty() && x.back() > 0 ? x.back() : 1.0;

  auto draw_bands = [&](Axes& ax) {
    for (size_t i = 0; i < frames.size(); ++i) {
      if (frames[i].kind == FrameKind::lost) ax.band(x[i], half_dt, kLostBand);
      if (frames[i].kind == FrameKind::missing) ax.band(x[i], half_dt, kMissingBand);
    }
  };

  static const char* kTitles[kDofs] = {"rotation about x", "rotation about y", "rotation about z",
                                       "translation x",    "translation y",    "translation z"};
  for (int d = 0; d < kDofs; ++d) {
    const int col = d < 3 ? 0 : 1;
    const int row = d % 3;
    const cv::Rect area(col * col_w, header + row * row_h, col_w, row_h);
    Series gt(frames.size(), nan), est(frames.size(), nan), sus(frames.size(), nan);
    Range range;
    for (size_t i = 0; i < frames.size(); ++i) {
      const FrameEval& f = frames[i];
      if (f.has_gt) gt[i] = f.gt[d];
      if (f.evaluated || f.reference) est[i] = f.est[d];
      if (f.kind == FrameKind::suspect) sus[i] = est[i];
      range.add(gt[i]);
      range.add(est[i]);
    }
    Axes ax(img, area, 0.0, x1, range, false, 0.02);
    draw_bands(ax);
    ax.frame(kTitles[d], d < 3 ? "deg" : "mm", row == 2 ? "time [s]" : "");
    const DofStats& st = r.per_dof[static_cast<size_t>(d)];
    if (st.mean_abs) {
      const int dec = d < 3 ? 3 : 2;
      ax.note("error mean|e| " + fmt(*st.mean_abs, dec) + ", max " + fmt(*st.max_abs, dec) +
              (st.jitter ? ", jitter " + fmt(*st.jitter, dec) : std::string()) +
              (d < 3 ? " deg" : " mm"));
    }
    ax.line(x, gt, kTruth, 2);
    ax.line(x, est, kEstimate, 1);
    ax.dots(x, sus, kSuspect, 3);
    ax.border();
  }

  {
    const cv::Rect area(0, header + 3 * row_h, options.width, row_h);
    Series rmse(frames.size(), nan);
    Range range;
    range.add(0.0);
    for (size_t i = 0; i < frames.size(); ++i)
      if (frames[i].evaluated) {
        rmse[i] = frames[i].rmse_mm;
        range.add(rmse[i]);
      }
    Axes ax(img, area, 0.0, x1, range, true, 0.01);
    draw_bands(ax);
    ax.frame("brain-cloud RMSE per frame (seed 000 eq. 1)", "mm", "time [s]");
    ax.line(x, rmse, kRmse, 1);
    if (r.rmse_global_mm)
      ax.hline(*r.rmse_global_mm, kRmse, "global " + fmt(*r.rmse_global_mm, 3) + " mm");
    ax.border();
  }

  std::vector<uchar> png;
  try {
    if (!cv::imencode(".png", img, png)) return make_error(where + "PNG encoding failed");
  } catch (const cv::Exception& e) {
    return make_error(where + "PNG encoding failed: " + e.what());
  }
  std::FILE* fp = std::fopen(path.c_str(), "wb");
  if (!fp) return make_error(where + "cannot open for writing");
  const size_t written = std::fwrite(png.data(), 1, png.size(), fp);
  const bool closed = std::fclose(fp) == 0;
  if (written != png.size() || !closed) return make_error(where + "write failed");
  return {};
}

}  // namespace headtrack::eval
