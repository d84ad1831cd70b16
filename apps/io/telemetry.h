#pragma once
/// \file
/// GoPro telemetry of a video file: the GPMF payloads of its 'gpmd' track
/// (apps/io/mp4_boxes.h finds and times them, apps/io/gpmf.h parses them),
/// gathered into streams GYRO, ACCL, CORI, IORI and GRAV with their sticky
/// properties (STNM, SIUN/UNIT, SCAL, ORIN, TSMP, STMP) and the device name
/// (DVNM).
///
/// Time: seconds from the start of the track's first payload, media time.
/// Payload j starts at its stts decode time s_j and lasts its stts duration
/// d_j; its n samples are spread evenly over it, sample i at s_j + i d_j / n.
/// The last payload's duration is whatever its stts entry says (GoPro writes
/// the nominal 1.001 s, a remuxer may write the time to the track's end).
///
/// Frames: the GoPro camera frame G (the gpmf-parser README's "IMU
/// Orientation" figure: X to the camera's left, Y out of its back, Z up;
/// right-handed) relates to the camera frame C (FLU, vision/camera_model.h)
/// by x_G = y_C, y_G = -x_C, z_G = z_C. ORIN gives each stored column's G axis
/// (upper case +, lower case -).

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "apps/io/mp4_boxes.h"
#include "vision/gyro_log.h"

namespace wallflow::io {

/// One stream over the whole track.
struct TelemetryStream {
  std::string key;     ///< "GYRO", "ACCL", "CORI", "IORI" or "GRAV".
  std::string device;  ///< DVNM of the device (DEVC) holding it.
  std::string name;    ///< STNM.
  std::string units;   ///< SIUN, or UNIT without one.
  std::string orin;    ///< ORIN, empty if absent.
  std::vector<double> scale;  ///< SCAL of the last payload (divisors; empty: 1).
  std::size_t elements = 0;   ///< Values per sample (3; 4 for quaternions w,x,y,z).
  std::vector<double> t_s;    ///< Sample times (s, see the file comment).
  std::vector<double> values; ///< t_s.size() x elements, sample-major, divided by SCAL.
  std::size_t payloads = 0;   ///< Payloads it appears in.
  std::uint64_t tsmp_last = 0;        ///< TSMP of its last payload (samples since recording start).
  std::optional<double> stmp_first_s; ///< STMP of its first payload (s since recording start).
  /// Samples per second over the payloads before the last (whose duration is
  /// uncertain); over the one payload if there is only one.
  double rate_hz = 0.0;

  std::size_t size() const { return t_s.size(); }
  double value(std::size_t sample, std::size_t element) const { return values[sample * elements + element]; }
};

struct Telemetry {
  std::string source;  ///< The file.
  std::string device;  ///< DVNM of the first device.
  std::size_t payloads = 0;
  std::uint32_t timescale = 0;    ///< The gpmd track's.
  double duration_s = 0.0;        ///< Sum of the payloads' durations.
  /// Movie time (s) at which the first payload starts, from the track's edit
  /// list (0 without one): telemetry time = movie time - presentation_start_s.
  double presentation_start_s = 0.0;
  std::vector<TelemetryStream> streams;
  /// Global settings from moov/udta (GPMF there, or the HERO5's FIRM box):
  std::string camera_model;          ///< MINF ("GoPro Max"), empty if absent.
  std::string firmware;              ///< FMWR or FIRM ("H19.03.01.30.00", "HD5.02.02.00.00").
  std::optional<bool> stabilised;    ///< EISE "Y"/"N": electronic stabilisation on.
  std::string stabiliser;            ///< EISA ("HS HLevel": HyperSmooth with horizon levelling).
  std::optional<double> readout_s;   ///< SROT: sensor readout time of a frame (s).

  /// The stream with this key, or nullptr.
  const TelemetryStream* Find(const std::string& key) const;
};

/// No 'gpmd' track (or one without payloads): the message says to pass --gyro FILE.
class NoTelemetryError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Reads the telemetry. Throws Mp4Error or GpmfError (one line naming the file,
/// the byte offset and the box or key) on a corrupt or truncated file,
/// NoTelemetryError if the file has no GPMF track.
Telemetry ReadTelemetry(const ByteSource& source);
Telemetry ReadTelemetry(const std::string& path);

/// The stored-column-to-C axis map of a three-axis stream in
/// vision::GyroAxisMap::Parse form ("y,-z,-x"), from ORIN, or else from an
/// STNM ending in "(z,x,y)"-style axis letters; nullopt if neither says.
std::optional<std::string> CameraAxesOf(const TelemetryStream& s);

/// The GYRO stream as a gyro log in its stored axes (t_s as above, rad/s).
/// Throws std::runtime_error naming the file if it has no GYRO stream, its
/// units are not rad/s, or it has fewer than two samples.
vision::GyroLog GyroLogOf(const Telemetry& t);

/// The stabiliser's orientation streams of GoPro HERO8+/MAX clips, as read
/// (docs/video.md has the measurements that fix the convention): CORI (camera
/// orientation) and IORI (image orientation relative to the camera) are unit
/// quaternions w,x,y,z, one per video frame, whose x, y, z are along the
/// camera axes x right, y down, z forward (OpenCV's camera frame F: x_F = -y_C,
/// y_F = -z_C, z_F = x_C), CORI_k = R_FW (world to camera at frame k) and
/// IORI_k = R_VF (camera to the image's virtual camera V). So the camera's
/// orientation is R_WF = CORI^-1 and the image's R_WV = (IORI CORI)^-1; the
/// rotation the image underwent from frame a to b is R_VaVb = (IORI_a CORI_a)
/// (IORI_b CORI_b)^-1. The logs below carry them relabelled into C axes
/// (q^C = (w, M v) with M the F-to-C axis map), so their MeanRate is in C.
/// Times are the streams' (telemetry time, as GYRO's).

/// R_WC of the camera body from CORI; nullopt without a CORI stream. Throws
/// std::runtime_error naming the file if CORI is not 4 values per sample.
std::optional<vision::OrientationLog> CameraOrientationOf(const Telemetry& t);

/// R_WV of the image from CORI and IORI; nullopt unless both are present.
/// Throws std::runtime_error naming the file if either is not 4 values per
/// sample or their sample times differ.
std::optional<vision::OrientationLog> ImageOrientationOf(const Telemetry& t);

/// The direction of gravity in the image: GRAV (a unit vector per frame in the
/// camera frame F, pointing down; R_WF GRAV is constant over a clip, docs/video.md)
/// turned into the image's frame V by IORI where present (g_V = R_VF g_F), else
/// left in F; relabelled into C axes.
struct ImageGravity {
  Eigen::Vector3d down_C = -Eigen::Vector3d::UnitZ();  ///< Mean over the frames, unit.
  double spread_rad = 0.0;  ///< RMS angle of the frames' directions from the mean.
  std::size_t samples = 0;
  std::string source;       ///< "FILE (GRAV, IORI)" or "FILE (GRAV)".
  std::vector<double> t_s;                 ///< Per frame: the stream's times,
  std::vector<Eigen::Vector3d> frames_down_C;  ///< and the unit directions.
};

/// nullopt without a GRAV stream (or if its mean is not a direction). Throws
/// std::runtime_error naming the file if GRAV is not 3 values per sample, or IORI's
/// samples are not GRAV's.
std::optional<ImageGravity> ImageGravityOf(const Telemetry& t);

/// CSV of a stream: header then one row per sample, t_s with 6 decimals and
/// each value with 6 decimals (the layout of the gpmf-parser reference CSVs).
std::string StreamCsv(const TelemetryStream& s, const std::string& header);

/// telemetry.json: device, payloads, track timing, and per stream its key,
/// device, name, units, ORIN, SCAL, camera axes, sample count and rate.
std::string TelemetryJson(const Telemetry& t);

}  // namespace wallflow::io
