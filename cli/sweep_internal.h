// Shared by the sweep engine (cli/sweep.cpp) and its output writers (cli/sweep_output.cpp).
#pragma once

#include "backends.h"
#include "sweep.h"

#include <string>
#include <vector>

namespace tegel::sweep_detail {

std::string joinNames(const std::vector<std::string>& v);  // "a, b, c"
std::string fmt(const char* f, double v);                   // printf of one number; inf as "inf"
// The backend knobs that are sweep axes (those with axis values), in registry order.
std::vector<const BackendKnob*> knobAxes();
// results.csv (measured points), results.json and results.md in the sweep folder.
void writeOutputs(const SweepConfig& cfg, const SweepResult& res, const std::string& cpu, int reps);

}  // namespace tegel::sweep_detail
