// Watching an episode: what happened step by step (positions, coverage, every failure with its
// cause, mode and effect), recorded from a world as it plays, and drawn as the last frame's
// picture (render_image) or as an animation of every frame: an animated GIF (giflib) or one
// self-contained HTML page (every frame as a PNG, a slider, play/pause, and per step what
// happened in words). `fmeanet render --animation` and `fmeanet render --checkpoint` /
// `fmeanet eval --record` write them; docs/formats.md, "Episode animations".
#pragma once

#include "fmea/env/config.hpp"
#include "fmea/env/map.hpp"
#include "fmea/env/render.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace fmea::env {

class CoverageWorld;

// A failure as the world drew it (the truth, not the diagnostic's report).
struct RecordedFailure {
  int agent = 0;
  Cell cell;
  int cause = 0;   // index into EpisodeRecording::cause_ids
  int mode = 0;    // into mode_ids
  int effect = 0;  // into effect_ids
  EffectKind kind = EffectKind::kNone;
};

// An agent's move onto a hazard cell from a cell of another class (as HazardEntryCounter
// counts them): the cause it exposes the agent to, whether or not a failure follows.
struct RecordedEntry {
  int agent = 0;
  Cell cell;
  int cause = 0;  // index into EpisodeRecording::cause_ids
};

// The world after reset (t = 0) or after step t.
struct EpisodeFrame {
  int t = 0;
  std::vector<Cell> positions;        // per agent
  std::vector<bool> alive;            // per agent
  std::vector<std::uint8_t> covered;  // W * H, 1 = credited
  std::vector<RecordedEntry> entries;      // hazard entries of this step
  std::vector<RecordedFailure> failures;  // drawn in this step
  double safe_coverage = 0.0;         // fraction of the safe cells
  int violations = 0;                 // so far
  double j_risk = 0.0;                // so far, under the truth
};

struct EpisodeRecording {
  Map map;
  std::vector<std::string> cause_ids, mode_ids, effect_ids;  // the world's truth
  std::vector<double> severity;       // per effect
  std::vector<double> class_weights;  // w_k, K + 1 entries (index 0 = safe)
  std::string title;                  // who played, where; frames add their step to it
  std::vector<EpisodeFrame> frames;   // frames[0] after reset
};

// Records one episode: call record() after reset() (t = 0: starts a new recording, keeping the
// title) and after every step(), e.g. as run_reference_episodes' observer.
class EpisodeRecorder {
 public:
  explicit EpisodeRecorder(std::string title = {}) { recording_.title = std::move(title); }
  void record(const CoverageWorld& world);
  const EpisodeRecording& recording() const { return recording_; }

 private:
  EpisodeRecording recording_;
};

// "agent 2 at (4, 7): obstacle_dense_corridor -> collision -> damage (severity 1.00, damage)".
std::string describe(const EpisodeRecording& recording, const RecordedFailure& failure);
// "agent 1 entered low_visibility at (3, 5)".
std::string describe(const EpisodeRecording& recording, const RecordedEntry& entry);

// Frame `frame` as a scene: trails up to it, its coverage and agents, every failure so far ringed;
// the title gains "t = T/LAST: coverage X%, V v, J_risk j" and the caption lists this step's
// hazard entries and failures (up to `caption_lines`, then "... and n more"), padded to
// `caption_lines` lines so every frame of an animation has the same height. Throws std::out_of_range for a frame not
// recorded.
Scene frame_scene(const EpisodeRecording& recording, std::size_t frame, int caption_lines = 3);

struct AnimationOptions {
  RenderOptions render{.cell_size = 20};
  double fps = 4.0;       // frames per second (0.5..60): GIF delays, the HTML page's playback
  int caption_lines = 3;  // failures listed under the map per frame (0..20)

  bool is_valid(std::string* error) const;
};

// Writes every frame of the recording as an animation; the format follows the extension: .gif
// (every frame, the palette shared, the last frame held 2 s) or .html (one self-contained page:
// the frames as PNG data, a slider, play/pause, the step's failures and the whole list of
// failures; opening it with #t=N shows frame N). Written like every other file (in memory, then
// renamed into place). Throws std::invalid_argument for another extension, invalid options or a
// recording without frames, std::runtime_error naming the file if drawing or writing fails.
void write_animation(const EpisodeRecording& recording, const std::string& path,
                     const AnimationOptions& options = {});

}  // namespace fmea::env
