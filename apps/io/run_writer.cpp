#include "apps/io/run_writer.h"

#include <fmt/format.h>
#include <stdexcept>
#include <system_error>

namespace wallflow::loop {

namespace {
/// Rows are written to the file once the buffer holds this many bytes.
constexpr std::size_t kFlushBytes = (1 << 16) - 512;
}  // namespace

RunWriter::RunWriter(const OutputDir& out, const std::string& header)
    : out_(&out), partial_(out.Path(".trajectory.csv.partial")) {
  file_.open(partial_, std::ios::binary | std::ios::trunc);
  if (!file_) throw std::runtime_error(fmt::format("{}: cannot open", partial_.string()));
  buffer_.reserve(1 << 16);
  buffer_ = header;
}

void RunWriter::AddRow(const std::string& row) {
  buffer_ += row;
  if (buffer_.size() > kFlushBytes) {
    file_ << buffer_;
    buffer_.clear();
  }
}

void RunWriter::CloseTrajectory() {
  file_ << buffer_;
  buffer_.clear();
  file_.flush();
  if (!file_) throw std::runtime_error(fmt::format("{}: write failed", partial_.string()));
  file_.close();
  std::error_code ec;
  std::filesystem::rename(partial_, out_->Path("trajectory.csv"), ec);
  if (ec) throw std::runtime_error(fmt::format("{}: cannot rename", partial_.string()));
}

void RunWriter::WriteSummary(const nlohmann::ordered_json& summary) const {
  WriteFileAtomic(out_->Path("summary.json"), summary.dump(2) + "\n");
}

void AddRunKeys(nlohmann::ordered_json& j, const std::string& world, const std::string& sensor,
                std::uint64_t seed, double wall_time_s, bool interrupted) {
  j["world"] = world;
  j["sensor"] = sensor;
  j["seed"] = seed;
  j["wall_time_s"] = wall_time_s;
  j["interrupted"] = interrupted;
}

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

TopView SliceTopView(const render::Scene& scene, double z_m) {
  TopView v;
  v.walls = render::SliceAtHeight(scene.meshes(), z_m);
  v.textureless.assign(v.walls.size(), false);
  for (std::size_t i = 0; i < v.walls.size(); ++i) {
    if (v.walls[i].mesh >= 0) {
      v.textureless[i] = scene.material_of(static_cast<unsigned>(v.walls[i].mesh)).textureless;
    }
  }
  return v;
}

}  // namespace wallflow::loop
