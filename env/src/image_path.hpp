// What the picture writers (render.cpp, recording.cpp) check of an output path before drawing.
#pragma once

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <stdexcept>
#include <string>

namespace fmea::env::internal {

// The path's extension in lower case (".PNG" -> ".png"): the format to write.
inline std::string lowercase_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

// Unlike data files, a picture is not given folders it lacks (a typo in --out stays an error):
// std::runtime_error "<prefix>cannot write 'PATH': folder 'F' does not exist".
inline void require_existing_folder(const std::string& path, const std::string& prefix = "") {
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (!parent.empty() && !std::filesystem::is_directory(parent)) {
    throw std::runtime_error(prefix + "cannot write '" + path + "': folder '" + parent.string() +
                             "' does not exist");
  }
}

}  // namespace fmea::env::internal
