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

#include <string>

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
