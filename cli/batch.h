// Batch rendering helpers for `tegel render`: output file names for several scenes and for
// animation frames, and the `--frames A-B` range.
//
// Naming rules (also in `tegel render --help`):
//  - `{scene}` in a path is replaced by the scene file's stem (scenes/orbit.json -> orbit).
//  - One printf-style integer pattern (%d, %4d, %04d) is the frame number (0-based, the
//    frame index of the animation; a still scene is frame 0).
//  - Several scenes and no `{scene}`: `_<stem>` is inserted before the extension
//    (out.png -> out_quick.png, out_orbit.png).
//  - An animated scene and no frame pattern in a per-frame output (-o, --heatmap):
//    `_%04d` is inserted before the extension (out.png -> out_0000.png ...).
//  - Per-scene outputs (--stats, --trace) cover all frames of a scene: a frame pattern in
//    them is an error.
//  - Two outputs that resolve to the same file (scenes with the same stem, -o equal to
//    --heatmap, ...) are an error (exit 2), found before anything is rendered.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace tegel {

// Number of printf-style integer patterns (%d, %4d, %04d) in `p`.
int countFramePatterns(const std::string& p);
bool hasScenePlaceholder(const std::string& p);
// "dir/name.ext" + "_x" -> "dir/name_x.ext" (no extension: appended).
std::string insertBeforeExtension(const std::string& p, const std::string& insert);
// Replaces every `{scene}` with `stem`.
std::string substituteScene(const std::string& p, const std::string& stem);
// Replaces the frame pattern (if any) with `frame`, printf-formatted.
std::string substituteFrame(const std::string& p, int frame);

// The pattern one scene uses for one output flag (see the rules above); InputError naming
// `flag` when the path has several frame patterns, or a frame pattern where none is allowed.
std::string outputPattern(const std::string& given, const std::string& sceneStem, bool severalScenes,
                          bool animated, bool perFrame, const std::string& flag);

struct FrameRange {
  int first = 0, last = 0;  // inclusive
};
// "A-B" (inclusive) or "A"; InputError naming `where` for anything else or B < A.
FrameRange parseFrameRange(const std::string& s, const std::string& where);

}  // namespace tegel

// ---------------------------------------------------------------------------------------
// Resumable batches (`tegel render --resume`, docs/reliability.md). Each finished frame is
// renamed into place on its own and recorded in a manifest beside the outputs; a rerun of the
// same command skips the frames whose files still match their record and renders the rest.

namespace tegel {

// FNV-1a, 64 bits: the content hash of the manifest (damage and truncation, not adversaries).
uint64_t fnv1a64(std::string_view data, uint64_t h = 0xcbf29ce484222325ull);
std::string hex64(uint64_t h);

// The manifest of the outputs of one image pattern: "<folder>/.<name>.tegel-resume" where
// <name> is the pattern's file name with its frame pattern as "#" (out/f_%04d.png ->
// out/.f_#.png.tegel-resume).
std::filesystem::path resumeManifestPath(const std::string& imagePattern);

// Temporaries of earlier, killed runs for these final paths (files.h temporaryFor:
// ".<name>.tmp<pid><ext>", any pid), removed; returns how many.
size_t removeStaleTemporaries(const std::vector<std::filesystem::path>& finals);

class ResumeManifest {
 public:
  // `config`: the hash of the scene, the files it reads and the options that change pixels.
  ResumeManifest(std::filesystem::path path, std::string config);
  // Reads the manifest if there is one (a torn last line, from a kill during its append, is
  // ignored). A manifest of another config is an InputError naming it, unless `force`.
  // Rewrites it (atomically) with the records still valid, then appends to it.
  void open(bool force);
  // Whether every file of `frame` is on disk as recorded (size and content hash).
  bool done(int frame, const std::vector<std::string>& files) const;
  // Records `frame` with its files as they are on disk now (one appended line).
  void record(int frame, const std::vector<std::string>& files);
  const std::filesystem::path& path() const { return path_; }

 private:
  struct FileRecord {
    std::string file;
    uint64_t size = 0;
    std::string hash;
  };
  std::filesystem::path path_;
  std::string config_;
  std::map<int, std::vector<FileRecord>> frames_;
};

}  // namespace tegel
