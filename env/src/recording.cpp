#include "fmea/env/recording.hpp"

#include "fmea/env/world.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/printable.hpp"
#include "image_path.hpp"

#include <boost/archive/iterators/base64_from_binary.hpp>
#include <boost/archive/iterators/transform_width.hpp>
#include <gif_lib.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
#include <iomanip>
#include <limits>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

namespace fmea::env {

void EpisodeRecorder::record(const CoverageWorld& world) {
  EpisodeRecording& r = recording_;
  if (world.t() == 0) {  // a new episode
    const semantics::Schema& schema = world.config().truth.schema;
    r.map = world.map();
    r.cause_ids = schema.cause_ids;
    r.mode_ids = schema.mode_ids;
    r.effect_ids = schema.effect_ids;
    const auto& severity = world.config().truth.severity;
    r.severity.assign(severity.data(), severity.data() + severity.size());
    const auto weights = world.class_risk_weights();
    r.class_weights.assign(weights.begin(), weights.end());
    r.frames.clear();
  }
  EpisodeFrame f;
  f.t = world.t();
  const auto positions = world.positions();
  f.positions.assign(positions.begin(), positions.end());
  for (const AgentInfo& info : world.last().infos) f.alive.push_back(info.alive);
  const Map& m = world.map();
  f.covered.resize(static_cast<std::size_t>(m.num_cells()));
  for (int y = 0; y < m.height; ++y) {
    for (int x = 0; x < m.width; ++x) {
      f.covered[static_cast<std::size_t>(y) * m.width + x] = world.covered({x, y}) ? 1 : 0;
    }
  }
  if (f.t > 0 && !r.frames.empty()) {
    const EpisodeFrame& before = r.frames.back();
    for (std::size_t a = 0; a < f.positions.size() && a < before.positions.size(); ++a) {
      const int k = m.at(f.positions[a]);
      if (k != 0 && m.at(before.positions[a]) != k) {
        f.entries.push_back({static_cast<int>(a), f.positions[a], k - 1});
      }
    }
  }
  if (f.t > 0) {
    for (const Failure& failure : world.last().failures) {
      const auto agent = static_cast<std::size_t>(failure.agent);
      f.failures.push_back({failure.agent, agent < positions.size() ? positions[agent] : Cell{},
                            failure.cause, failure.true_mode, failure.true_effect, failure.kind});
    }
  }
  f.safe_coverage = world.safe_coverage();
  f.violations = world.stats().violations;
  f.j_risk = world.stats().j_risk;
  r.frames.push_back(std::move(f));
}

namespace {

const std::string& id_or(const std::vector<std::string>& ids, int index, std::string* scratch) {
  if (index >= 0 && static_cast<std::size_t>(index) < ids.size()) {
    return ids[static_cast<std::size_t>(index)];
  }
  *scratch = "#";
  *scratch += std::to_string(index);  // (not "#" + ...: GCC 12 warns wrongly of -Wrestrict)
  return *scratch;
}

std::string status_line(const EpisodeRecording& r, const EpisodeFrame& f) {
  std::ostringstream o;
  o << "t = " << f.t << "/" << r.frames.back().t << ": coverage " << std::fixed
    << std::setprecision(1) << 100.0 * f.safe_coverage << "%, V " << f.violations
    << ", J_risk " << std::setprecision(2) << f.j_risk;
  return o.str();
}

}  // namespace

std::string describe(const EpisodeRecording& r, const RecordedFailure& failure) {
  std::string a, b, c;
  std::ostringstream o;
  o << "agent " << failure.agent << " at (" << failure.cell.x << ", " << failure.cell.y
    << "): " << id_or(r.cause_ids, failure.cause, &a) << " -> "
    << id_or(r.mode_ids, failure.mode, &b) << " -> " << id_or(r.effect_ids, failure.effect, &c);
  if (failure.effect >= 0 && static_cast<std::size_t>(failure.effect) < r.severity.size()) {
    o << " (severity " << std::fixed << std::setprecision(2)
      << r.severity[static_cast<std::size_t>(failure.effect)] << ", " << to_string(failure.kind)
      << ")";
  }
  return o.str();
}

std::string describe(const EpisodeRecording& r, const RecordedEntry& entry) {
  std::string scratch;
  std::ostringstream o;
  o << "agent " << entry.agent << " entered " << id_or(r.cause_ids, entry.cause, &scratch)
    << " at (" << entry.cell.x << ", " << entry.cell.y << ")";
  return o.str();
}

namespace {

// What happened in a frame's step, in words: its hazard entries, then its failures.
std::vector<std::string> step_events(const EpisodeRecording& r, const EpisodeFrame& f) {
  std::vector<std::string> lines;
  for (const RecordedEntry& entry : f.entries) lines.push_back(describe(r, entry));
  for (const RecordedFailure& failure : f.failures) lines.push_back(describe(r, failure));
  return lines;
}

}  // namespace

Scene frame_scene(const EpisodeRecording& r, std::size_t frame, int caption_lines) {
  if (frame >= r.frames.size()) {
    throw std::out_of_range("frame_scene: frame " + std::to_string(frame) + " of a recording of " +
                            std::to_string(r.frames.size()));
  }
  const EpisodeFrame& f = r.frames[frame];
  Scene s;
  s.map = r.map;
  s.cause_ids = r.cause_ids;
  s.class_weights = r.class_weights;
  s.covered = f.covered;
  s.alive = f.alive;
  s.trails.assign(f.positions.size(), {});
  for (std::size_t i = 0; i <= frame; ++i) {
    const EpisodeFrame& g = r.frames[i];
    for (std::size_t a = 0; a < g.positions.size() && a < s.trails.size(); ++a) {
      s.trails[a].push_back(g.positions[a]);
    }
    for (const RecordedFailure& failure : g.failures) s.failure_cells.push_back(failure.cell);
  }
  s.title = (r.title.empty() ? "" : r.title + ", ") + status_line(r, f);
  const int lines = std::max(0, caption_lines);
  const std::vector<std::string> events = step_events(r, f);
  const auto shown = std::min<std::size_t>(events.size(), static_cast<std::size_t>(lines));
  for (std::size_t i = 0; i < shown; ++i) {
    if (i + 1 == shown && events.size() > shown) {
      s.caption.push_back("... and " + std::to_string(events.size() - i) + " more");
    } else {
      s.caption.push_back(events[i]);
    }
  }
  if (lines > 0 && events.empty()) s.caption.push_back("no hazard entered in this step");
  s.caption.resize(static_cast<std::size_t>(lines));  // same height in every frame
  return s;
}

bool AnimationOptions::is_valid(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error) *error = message;
    return false;
  };
  if (!(fps >= 0.5 && fps <= 60.0)) {
    return fail("fps = " + std::to_string(fps) + ", expected 0.5..60 frames per second");
  }
  if (caption_lines < 0 || caption_lines > 20) {
    return fail("caption_lines = " + std::to_string(caption_lines) + ", expected 0..20");
  }
  if (render.cell_size < 2 || render.cell_size > 400) {
    return fail("cell_size = " + std::to_string(render.cell_size) + ", expected 2..400 pixels");
  }
  return true;
}

namespace {

// The options every frame is drawn with: one page size, the largest any frame needs.
RenderOptions frame_options(const EpisodeRecording& r, const AnimationOptions& options) {
  RenderOptions o = options.render;
  for (std::size_t i = 0; i < r.frames.size(); ++i) {
    const PageSize size = page_size(frame_scene(r, i, options.caption_lines), options.render);
    o.min_width = std::max(o.min_width, size.width);
    o.min_height = std::max(o.min_height, size.height);
  }
  return o;
}

// ---- GIF (giflib) ----

struct GifCloser {
  void operator()(GifFileType* gif) const {
    int error = 0;
    EGifCloseFile(gif, &error);
  }
};

int append_gif_bytes(GifFileType* gif, const GifByteType* data, int length) {
  static_cast<std::string*>(gif->UserData)->append(reinterpret_cast<const char*>(data),
                                                   static_cast<std::size_t>(length));
  return length;
}

// Maps each colour to the nearest of a palette, remembering the answers (a frame has a few
// thousand distinct colours, mostly the map's and the anti-aliased edges').
class PaletteMapper {
 public:
  explicit PaletteMapper(std::vector<GifColorType> palette) : palette_(std::move(palette)) {}
  GifByteType index(std::uint8_t r, std::uint8_t g, std::uint8_t b) {
    const std::uint32_t key = (std::uint32_t{r} << 16) | (std::uint32_t{g} << 8) | b;
    if (auto it = cache_.find(key); it != cache_.end()) return it->second;
    int best = 0;
    long best_d = std::numeric_limits<long>::max();
    for (std::size_t i = 0; i < palette_.size(); ++i) {
      const long dr = long{r} - palette_[i].Red, dg = long{g} - palette_[i].Green,
                 db = long{b} - palette_[i].Blue;
      const long d = 3 * dr * dr + 4 * dg * dg + 2 * db * db;
      if (d < best_d) best_d = d, best = static_cast<int>(i);
    }
    const auto chosen = static_cast<GifByteType>(best);
    cache_.emplace(key, chosen);
    return chosen;
  }

 private:
  std::vector<GifColorType> palette_;
  std::unordered_map<std::uint32_t, GifByteType> cache_;
};

void check_gif(int status, GifFileType* gif, const std::string& path) {
  if (status != GIF_OK) {
    throw std::runtime_error("cannot encode '" + path + "': " + GifErrorString(gif->Error));
  }
}

std::string encode_gif(const EpisodeRecording& r, const AnimationOptions& options,
                       const RenderOptions& render, const std::string& path) {
  // One palette for every frame, so that colours never flicker: the 256 colours most used in
  // the first and the last frame (between them the map, every class, the coverage, the trails and
  // the text), exact; anti-aliased edges in between take the nearest. (giflib's median-cut
  // GifQuantizeBuffer keeps 5 bits per channel, which shifts even the flat colours.)
  const RgbImage first = render_rgb(frame_scene(r, 0, options.caption_lines), render);
  const RgbImage last =
      render_rgb(frame_scene(r, r.frames.size() - 1, options.caption_lines), render);
  const int w = first.width, h = first.height;
  const std::size_t pixels = static_cast<std::size_t>(w) * h;
  std::unordered_map<std::uint32_t, std::size_t> uses;
  for (const RgbImage* image : {&first, &last}) {
    for (std::size_t i = 0; i < pixels; ++i) {
      const std::uint8_t* p = &image->pixels[3 * i];
      ++uses[(std::uint32_t{p[0]} << 16) | (std::uint32_t{p[1]} << 8) | p[2]];
    }
  }
  std::vector<std::pair<std::size_t, std::uint32_t>> by_use;
  by_use.reserve(uses.size());
  for (const auto& [color, count] : uses) by_use.emplace_back(count, color);
  const std::size_t kept = std::min<std::size_t>(256, by_use.size());
  std::partial_sort(by_use.begin(), by_use.begin() + static_cast<std::ptrdiff_t>(kept),
                    by_use.end(), std::greater<>());
  std::vector<GifColorType> palette(256, GifColorType{0, 0, 0});
  for (std::size_t i = 0; i < kept; ++i) {
    const std::uint32_t c = by_use[i].second;
    palette[i] = {static_cast<GifByteType>(c >> 16), static_cast<GifByteType>(c >> 8),
                  static_cast<GifByteType>(c)};
  }
  palette.resize(kept);  // nearest among the used ones only
  PaletteMapper mapper(palette);

  std::string bytes;
  int error = 0;
  std::unique_ptr<GifFileType, GifCloser> gif(EGifOpen(&bytes, append_gif_bytes, &error));
  if (!gif) throw std::runtime_error("cannot encode '" + path + "': " + GifErrorString(error));
  EGifSetGifVersion(gif.get(), true);
  std::vector<GifColorType> table = palette;
  table.resize(256, GifColorType{0, 0, 0});  // a GIF colour table has 2^k entries
  std::unique_ptr<ColorMapObject, decltype(&GifFreeMapObject)> map(
      GifMakeMapObject(256, table.data()), &GifFreeMapObject);
  check_gif(EGifPutScreenDesc(gif.get(), w, h, 8, 0, map.get()), gif.get(), path);
  // Loop forever (the NETSCAPE2.0 application extension).
  check_gif(EGifPutExtensionLeader(gif.get(), APPLICATION_EXT_FUNC_CODE), gif.get(), path);
  check_gif(EGifPutExtensionBlock(gif.get(), 11, "NETSCAPE2.0"), gif.get(), path);
  const unsigned char loop[3] = {1, 0, 0};
  check_gif(EGifPutExtensionBlock(gif.get(), 3, loop), gif.get(), path);
  check_gif(EGifPutExtensionTrailer(gif.get()), gif.get(), path);

  const int delay = static_cast<int>(std::lround(100.0 / options.fps));  // 1/100 s
  std::vector<GifByteType> previous, indices(pixels);
  for (std::size_t frame = 0; frame < r.frames.size(); ++frame) {
    const RgbImage image =
        frame == 0 ? first
        : frame + 1 == r.frames.size()
            ? last
            : render_rgb(frame_scene(r, frame, options.caption_lines), render);
    for (std::size_t i = 0; i < pixels; ++i) {
      indices[i] = mapper.index(image.pixels[3 * i], image.pixels[3 * i + 1],
                                image.pixels[3 * i + 2]);
    }
    // Only the rectangle that changed since the previous frame (which stays: disposal 1).
    int x0 = 0, y0 = 0, x1 = w - 1, y1 = h - 1;
    if (!previous.empty()) {
      x0 = w, y0 = h, x1 = -1, y1 = -1;
      for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
          const std::size_t i = static_cast<std::size_t>(y) * w + x;
          if (indices[i] == previous[i]) continue;
          x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
        }
      }
      if (x1 < 0) x0 = y0 = x1 = y1 = 0;  // nothing changed: one pixel, as it was
    }
    GraphicsControlBlock gcb;
    gcb.DisposalMode = DISPOSE_DO_NOT;
    gcb.UserInputFlag = false;
    gcb.DelayTime = frame + 1 == r.frames.size() ? 200 : delay;
    gcb.TransparentColor = NO_TRANSPARENT_COLOR;
    GifByteType extension[4];
    EGifGCBToExtension(&gcb, extension);
    check_gif(EGifPutExtension(gif.get(), GRAPHICS_EXT_FUNC_CODE, 4, extension), gif.get(), path);
    const int cw = x1 - x0 + 1, ch = y1 - y0 + 1;
    check_gif(EGifPutImageDesc(gif.get(), x0, y0, cw, ch, false, nullptr), gif.get(), path);
    for (int y = y0; y <= y1; ++y) {
      check_gif(EGifPutLine(gif.get(), &indices[static_cast<std::size_t>(y) * w + x0], cw),
                gif.get(), path);
    }
    previous = indices;
  }
  GifFileType* raw = gif.release();
  if (EGifCloseFile(raw, &error) != GIF_OK) {
    throw std::runtime_error("cannot encode '" + path + "': " + GifErrorString(error));
  }
  return bytes;
}

// ---- HTML ----

std::string base64(const std::string& bytes) {
  using namespace boost::archive::iterators;
  using Encoder = base64_from_binary<transform_width<std::string::const_iterator, 6, 8>>;
  std::string out(Encoder(bytes.begin()), Encoder(bytes.end()));
  out.append((3 - bytes.size() % 3) % 3, '=');
  return out;
}

// JSON inside <script>: "</" would end the element.
std::string script_json(const nlohmann::json& value) {
  std::string text = value.dump();
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    out += text[i];
    if (text[i] == '<' && i + 1 < text.size() && text[i + 1] == '/') out += '\\';
  }
  return out;
}

constexpr const char* kPageStyle = R"(
body { font-family: sans-serif; margin: 1.2em; color: #222; }
h1 { font-size: 1.2em; }
#controls { display: flex; gap: 0.8em; align-items: center; margin: 0.6em 0; }
#t { width: 32em; }
#step { font-family: monospace; min-height: 3.6em; white-space: pre-line; }
#frame { min-width: 18em; image-rendering: pixelated; }
table { border-collapse: collapse; font-size: 0.9em; }
td, th { border: 1px solid #ccc; padding: 0.15em 0.5em; text-align: left; }
tr.current { background: #ffe9a8; }
)";

// Shows frame i (the slider, the picture, the step's text); #t=N in the address picks the frame.
constexpr const char* kPageScript = R"(
const slider = document.getElementById("t");
const picture = document.getElementById("frame");
const label = document.getElementById("label");
const step = document.getElementById("step");
const play = document.getElementById("play");
let timer = null;
function show(i) {
  i = Math.max(0, Math.min(frames.length - 1, i | 0));
  slider.value = i;
  picture.src = "data:image/png;base64," + frames[i];
  label.textContent = "t = " + steps[i].t + " / " + steps[steps.length - 1].t;
  step.textContent = steps[i].text;
  document.body.dataset.frame = i;
  for (const row of document.querySelectorAll("tr[data-t]")) {
    row.classList.toggle("current", Number(row.dataset.t) === steps[i].t);
  }
}
function stop() { if (timer !== null) { clearInterval(timer); timer = null; } play.textContent = "Play"; }
play.addEventListener("click", () => {
  if (timer !== null) { stop(); return; }
  if (Number(slider.value) >= frames.length - 1) show(0);
  play.textContent = "Pause";
  timer = setInterval(() => {
    if (Number(slider.value) >= frames.length - 1) { stop(); return; }
    show(Number(slider.value) + 1);
  }, 1000 / fps);
});
slider.addEventListener("input", () => { stop(); show(Number(slider.value)); });
const wanted = /^#t=(\d+)$/.exec(location.hash);
show(wanted ? Number(wanted[1]) : 0);
)";

// The page's frames are the map alone (the title and the step's failures are text beside it);
// the legend is drawn once, under the slider, on the picture of the whole episode.
std::string encode_html(const EpisodeRecording& r, const AnimationOptions& options) {
  RenderOptions map_only = options.render;
  map_only.legend = false;
  nlohmann::json frames = nlohmann::json::array(), steps = nlohmann::json::array();
  for (std::size_t i = 0; i < r.frames.size(); ++i) {
    const EpisodeFrame& f = r.frames[i];
    Scene scene = frame_scene(r, i, 0);
    scene.title.clear();
    frames.push_back(base64(render_png(scene, map_only)));
    std::string text = status_line(r, f);
    for (const std::string& line : step_events(r, f)) {
      text += '\n';
      text += line;
    }
    steps.push_back({{"t", f.t}, {"text", text}});
  }
  const std::string whole =
      base64(render_png(frame_scene(r, r.frames.size() - 1, 0), options.render));
  using semantics::html_escape;
  std::ostringstream h;
  const std::string title = r.title.empty() ? "fmeanet episode" : r.title;
  h << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>"
    << html_escape(title) << "</title>\n<style>" << kPageStyle << "</style>\n</head>\n<body>\n"
    << "<h1>" << html_escape(title) << "</h1>\n"
    << "<div id=\"controls\"><button id=\"play\" type=\"button\">Play</button>"
    << "<input id=\"t\" type=\"range\" min=\"0\" max=\"" << r.frames.size() - 1
    << "\" value=\"0\" aria-label=\"step\"><span id=\"label\"></span></div>\n"
    << "<img id=\"frame\" alt=\"the world at the chosen step\">\n<p id=\"step\"></p>\n";
  h << "<h2>The whole episode</h2>\n<img id=\"whole\" alt=\"every trail and failure of the "
    << "episode, with the legend\" src=\"data:image/png;base64," << whole << "\">\n";
  h << "<h2>Failures (what the world drew; the diagnostic's reports may differ)</h2>\n";
  int count = 0;
  std::ostringstream rows;
  for (const EpisodeFrame& f : r.frames) {
    for (const RecordedFailure& failure : f.failures) {
      ++count;
      std::string a, b, c;
      rows << "<tr data-t=\"" << f.t << "\"><td>" << f.t << "</td><td>" << failure.agent
           << "</td><td>(" << failure.cell.x << ", " << failure.cell.y << ")</td><td>"
           << html_escape(id_or(r.cause_ids, failure.cause, &a)) << "</td><td>"
           << html_escape(id_or(r.mode_ids, failure.mode, &b)) << "</td><td>"
           << html_escape(id_or(r.effect_ids, failure.effect, &c)) << "</td><td>"
           << to_string(failure.kind) << "</td></tr>\n";
    }
  }
  if (count == 0) {
    h << "<p>None in this episode.</p>\n";
  } else {
    h << "<table>\n<tr><th>t</th><th>agent</th><th>cell</th><th>cause</th><th>mode</th>"
      << "<th>effect</th><th>consequence</th></tr>\n"
      << rows.str() << "</table>\n";
  }
  h << "<script>\nconst fps = " << options.fps << ";\nconst frames = " << script_json(frames)
    << ";\nconst steps = " << script_json(steps) << ";\n"
    << kPageScript << "</script>\n</body>\n</html>\n";
  return h.str();
}

}  // namespace

void write_animation(const EpisodeRecording& r, const std::string& path,
                     const AnimationOptions& options) {
  std::string error;
  if (!options.is_valid(&error)) {
    throw std::invalid_argument("'" + path + "': invalid animation options: " + error);
  }
  if (r.frames.empty()) {
    throw std::invalid_argument("'" + path + "': the recording holds no frame");
  }
  const std::string ext = internal::lowercase_extension(path);
  if (ext != ".gif" && ext != ".html") {
    throw std::invalid_argument("'" + path + "' has extension '" + ext +
                                "', expected .gif or .html");
  }
  internal::require_existing_folder(path);
  const std::string bytes = ext == ".gif"
                                ? encode_gif(r, options, frame_options(r, options), path)
                                : encode_html(r, options);
  semantics::write_file_atomic(path, bytes);
}

}  // namespace fmea::env
