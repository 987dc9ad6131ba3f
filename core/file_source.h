// Where the scene loader and the mesh readers get the bytes of their input files: the disk
// (the default), the disk while recording every file read (rank 0 of a distributed render),
// or a set of recorded files replayed from memory (the other ranks, which need no shared
// file system: cli/distributed.h broadcasts the recording). Only the read sites of
// core/scene_loader.cpp and core/mesh_reader.cpp go through it; the mode is process-wide.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>

namespace tegel {

// path as the loader spelled it -> the file's bytes
using FileSet = std::map<std::string, std::string>;

namespace file_source {

enum class Mode { Disk, Record, Replay };
Mode mode();
// Disk -> Record: every file read from now on is also kept.
void startRecording();
// Record -> Disk: the files read since startRecording().
FileSet stopRecording();
// -> Replay: reads come from `files` only; a path not in it reads as a missing file.
void startReplay(FileSet files);
// -> Disk (drops a recording or a replayed set).
void reset();

enum class Kind { Missing, NotRegular, File };
// What `p` is (and its size in bytes, for a file), on disk or in the replayed set.
Kind stat(const std::filesystem::path& p, uintmax_t* size = nullptr);
// The whole file; InputError "<p>: cannot open file" when it cannot be read (recorded in
// Record mode).
std::string read(const std::filesystem::path& p);
// Record mode: keeps the bytes of a file another reader opened itself (assimp's own IO
// system); no-op otherwise.
void note(const std::filesystem::path& p);
// Replay mode: the replayed bytes of `p`, or nullptr (also in the other modes).
const std::string* replayed(const std::string& p);

// A FileSet as one byte string and back (std::runtime_error for a damaged string).
std::string pack(const FileSet& files);
FileSet unpack(std::string_view bytes);

}  // namespace file_source
}  // namespace tegel
