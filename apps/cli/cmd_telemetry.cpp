// `wallflow telemetry`: the GoPro telemetry (GPMF) of a video file as CSVs and
// a JSON summary (apps/io/telemetry.h does the work).
#include <cstdio>
#include <memory>
#include <string>

#include "apps/cli/commands.h"
#include "apps/io/telemetry.h"
#include "apps/io/outputs.h"

namespace wallflow::apps {
namespace {

struct TelemetryArgs {
  std::string video, out;
};

void Run(const TelemetryArgs& a) {
  // Read everything before the output folder exists: a bad file leaves none.
  const io::Telemetry t = io::ReadTelemetry(a.video);
  const io::TelemetryStream* gyro = t.Find("GYRO");
  const io::TelemetryStream* accl = t.Find("ACCL");
  if (!gyro && !accl) {
    throw std::runtime_error(a.video + ": the telemetry has neither GYRO nor ACCL; pass --gyro FILE to video");
  }
  const std::filesystem::path out_dir =
      a.out.empty() ? loop::DefaultOutDir("telemetry") : std::filesystem::path(a.out);
  loop::OutputDir out(out_dir);
  const char* xyz = "t_s,c0,c1,c2";
  if (gyro) loop::WriteFileAtomic(out.Path("gyro.csv"), io::StreamCsv(*gyro, xyz));
  if (accl) loop::WriteFileAtomic(out.Path("accl.csv"), io::StreamCsv(*accl, xyz));
  if (const io::TelemetryStream* cori = t.Find("CORI")) {
    loop::WriteFileAtomic(out.Path("cori.csv"), io::StreamCsv(*cori, "t_s,w,x,y,z"));
  }
  loop::WriteFileAtomic(out.Path("telemetry.json"), io::TelemetryJson(t));
  out.Commit();
  std::printf("%s: %s, %zu payloads, %.3f s:", out_dir.string().c_str(), t.device.c_str(), t.payloads,
              t.duration_s);
  for (const io::TelemetryStream& s : t.streams) std::printf(" %s %zu (%.1f Hz)", s.key.c_str(), s.size(), s.rate_hz);
  std::printf("\n");
}

}  // namespace

void AddTelemetryCommand(CLI::App& app) {
  auto a = std::make_shared<TelemetryArgs>();
  CLI::App* sub = AddCommand(app, "telemetry", R"(
Read the GoPro telemetry (GPMF track) of an MP4 or QuickTime file: writes gyro.csv and
accl.csv (t_s,c0,c1,c2: seconds from the first payload, values in stored axis order, in
SIUN units), cori.csv (t_s,w,x,y,z) when present, and telemetry.json (docs/video.md).
Example: wallflow telemetry --video data/gopro/karma.mp4 --out runs/karma-telemetry
)", nullptr);
  sub->add_option("--video", a->video, "Video file with a GPMF track (MP4 or MOV)")->required();
  sub->add_option("--out", a->out, "Output folder (default: a fresh folder under runs/)");
  sub->callback([a] { Run(*a); });
}

}  // namespace wallflow::apps
