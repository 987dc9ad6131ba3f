// The backend registry: the one table that knows every backend (core knows none). Each
// entry gives a backend's name, description, factory, command-line knobs (its own config
// struct's settings) and counter group; the option parser, `--help`, `tegel sweep`'s axes,
// `tegel bench` and `--stats` all read it.
//
// The built-in backends are listed in cli/backends.cpp (an explicit list, not self-registering
// objects in raster/ and raytrace/: those are static libraries, and an object file that only
// holds a registrar is dropped by the linker unless something references it). Any other code
// linked into the program (a test's own backend, tests/test_backend_registry.cpp) adds an
// entry with a static BackendRegistrar in its own file: nothing else needs to change.
#pragma once

#include "core/backend.h"

#include <deque>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace tegel {

// One backend-only setting, as a command-line flag and a knob value (BackendKnobs).
struct BackendKnob {
  enum class Kind : uint8_t {
    Int,       // --flag N, N in [min, max]
    FlagOff,   // --flag sets the knob to 0 (e.g. --no-hiz)
    FlagOn,    // --flag sets the knob to 1 (e.g. --coverage-debug)
  };
  std::string name;  // knob name: BackendKnobs key, sweep axis ("sah_bins")
  std::string flag;  // command-line flag ("--sah-bins")
  Kind kind = Kind::Int;
  std::string help;
  int min = 0, max = 0;      // Int only
  int defaultValue = 0;      // the backend's default
  std::string defaultText;   // how the default reads in sweep outputs ("16"; "scene" for -1)
  std::vector<std::string> axisValues;  // non-empty: a `tegel sweep` axis with these defaults
};

struct BackendEntry {
  std::string name;         // --backend NAME, render.backend
  std::string description;  // one line for --help
  std::string prepareWhat;  // what prepare() builds, for the trace ("BVH build")
  std::vector<BackendKnob> knobs;
  // Render options of core that have no effect in this backend (sweep: an axis over them is
  // swept on the first backend in which it acts): "math", "max_depth", "min_weight".
  std::vector<std::string> ignores;
  const CounterGroup* counters = nullptr;  // its Counters::backend group, if it counts one
  // Builds the backend from its knob values (only this entry's knobs; absent: the default).
  // Throws InputError when the backend is unavailable.
  std::function<std::unique_ptr<Backend>(const BackendKnobs&)> create;
  // Extra checks of resolved options against the scene (InputError), or empty.
  std::function<void(const Scene&, const RenderOptions&)> check;

  const BackendKnob* knob(const std::string& knobName) const;
  // The knob's value in `knobs`, else its default (the knob must be this entry's).
  int knobValue(const BackendKnobs& knobs, const std::string& knobName) const;
};

// Every registered backend: the built-ins first (raster, ray, reference), then any others in
// the order they registered.
const std::deque<BackendEntry>& backendRegistry();  // a deque: entries never move
// Adds an entry (a name already registered is a programming error: std::logic_error).
void registerBackend(BackendEntry entry);
struct BackendRegistrar {
  explicit BackendRegistrar(BackendEntry entry) { registerBackend(std::move(entry)); }
};

const BackendEntry* findBackend(const std::string& name);  // nullptr when unknown
// `name` when registered, else InputError "<where>: unknown backend 'x' (raster, ray, ...)".
std::string parseBackend(const std::string& name, const std::string& where);
std::string backendNames(const std::string& sep = ", ");  // "raster, ray, reference"

// Every knob of every backend, once per name (the first definition), in registry order;
// with the names of the backends that have it.
struct KnobUse {
  const BackendKnob* knob;
  std::vector<std::string> backends;
};
std::vector<KnobUse> allKnobs();

// The backend named `name` with the given knob values (InputError for an unknown name, a
// knob it does not have, or an unavailable backend).
std::unique_ptr<Backend> createBackend(const std::string& name, const BackendKnobs& knobs = {});
inline std::unique_ptr<Backend> createBackend(const RenderOptions& opt) { return createBackend(opt.backend, opt.knobs); }

}  // namespace tegel
