// `wallflow qcurve`: the raw command q(theta) for the single infinite wall
// (the paper's Figures 2 and 4), its equilibria and the basin of theta_r.
#include <cmath>
#include <cstdio>
#include <fmt/format.h>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "apps/cli/cmd_sim3d.h"
#include "apps/cli/commands.h"
#include "apps/io/outputs.h"
#include "apps/io/parse.h"
#include "apps/io/plots.h"
#include "apps/run/qcurve_run.h"
#include "control/frames.h"

namespace wallflow::apps {
namespace {

struct QCurveArgs {
  std::string config, theta_r, mask, bearings = "80", points = "720", form = "paper", out;
  std::vector<std::string> overlay_masks;
};

void Run(const QCurveArgs& a) {
  loop::QCurveConfig c;
  c.theta_ref_rad = loop::ParseAngleRad(a.theta_r, "--theta-r");
  if (!a.mask.empty()) c.mask_ranges_rad = loop::ParseRanges(a.mask, "--mask");
  c.mask_text = a.mask;
  const double n = loop::ParseFinite(a.bearings, "--bearings");
  if (n < 4 || n != std::floor(n) || static_cast<long long>(n) % 4 != 0 || n > 1e6) {
    throw std::invalid_argument(
        fmt::format("--bearings: must be a positive multiple of 4 (got '{}')", a.bearings));
  }
  c.bearings = static_cast<std::size_t>(n);
  const double p = loop::ParseFinite(a.points, "--points");
  if (p < 8 || p != std::floor(p) || p > 1e6) {
    throw std::invalid_argument(fmt::format("--points: must be an integer >= 8 (got '{}')", a.points));
  }
  c.points = static_cast<std::size_t>(p);
  c.form = loop::ParseDerivativeForm(a.form, "--form");
  for (const auto& m : a.overlay_masks) {
    c.overlay_masks.push_back({m, loop::ParseRanges(m, "--overlay-mask")});
  }
  const std::filesystem::path out_dir =
      a.out.empty() ? loop::DefaultOutDir("qcurve") : std::filesystem::path(a.out);

  const loop::QCurveResult r = loop::ComputeQCurve(c);
  loop::OutputDir out(out_dir);
  loop::WriteQCurveOutputs(c, r, out);
  out.Commit();

  std::printf("q(theta) for theta_r = %.6f rad (%.2f deg), %zu bearings%s\n", c.theta_ref_rad,
              c.theta_ref_rad * 180.0 / kPi, c.bearings,
              c.mask_text.empty() ? ", full flow" : (", flow in " + c.mask_text).c_str());
  std::fputs(loop::EquilibriaText(r.equilibria, r.basin, r.basin_note).c_str(), stdout);
  for (const auto& o : r.overlays) {
    std::printf("overlay mask %s: slope at theta_r %+.6f\n", o.label.c_str(), o.slope_at_theta_r);
  }
  std::printf("wrote %s (qcurve.csv, qcurve.png, summary.json)\n", out_dir.string().c_str());
}

}  // namespace

void AddQCurveCommand(CLI::App& app) {
  auto a = std::make_shared<QCurveArgs>();
  CLI::App* sub = AddCommand(app, "qcurve", R"(
Compute the raw command q(theta) (eq. 7; with --mask the Section 3 missing-flow form) of
the wall follower for a single infinite wall seen by the ideal sensor, over a full
circle of headings theta, at unit gain (the integral as written, by quadrature over the
bearings). Lists the equilibria (q = 0) with their stability and the basin of theta_r.
Writes qcurve.csv (theta_rad,q), qcurve.png and summary.json into --out.
Example: wallflow qcurve --theta-r 3pi/2 --out runs/fig2
         wallflow qcurve --theta-r 0 --mask 0:40deg,100:130deg --out runs/fig4
)", &a->config);
  sub->add_option("--theta-r", a->theta_r,
                  "Desired heading relative to the wall (rad, or 90deg, 3pi/2); 0 = wall on the left")
      ->required();
  sub->add_option("--mask", a->mask,
                  "Bearing ranges where flow is present, e.g. 0:40deg,100:130deg (default: all)");
  sub->add_option("--bearings", a->bearings, "Number of bearings N (multiple of 4)")
      ->capture_default_str();
  sub->add_option("--points", a->points, "Number of theta samples over [0, 2 pi)")
      ->capture_default_str();
  sub->add_option("--form", a->form,
                  "Derivative form: paper (tan as written), regularized, model")
      ->capture_default_str();
  sub->add_option("--overlay-mask", a->overlay_masks,
                  "Extra masks drawn on qcurve.png for comparison (repeatable)")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  sub->add_option("--out", a->out, "Output folder (default: a fresh folder under runs/)");
  const auto run_3d = AddQCurve3DOptions(sub);  // --controller 3d (apps/cli/cmd_sim3d.h)
  sub->callback([a, run_3d] {
    if (!run_3d()) Run(*a);
  });
}

}  // namespace wallflow::apps
