#pragma once
// Subcommands register themselves here, one translation unit each, so adding a command touches no
// other file. Only cli/ parses arguments and prints results.
#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

#include "capture/plan.h"
#include "core/vec.h"

namespace pf::cli {

using Runner = std::function<int()>;
using Setup = std::function<Runner(CLI::App& sub)>;

struct Command {
  std::string name, description;
  Setup setup;
};
std::vector<Command>& commands();

struct Registrar {
  Registrar(std::string name, std::string description, Setup setup) {
    commands().push_back({std::move(name), std::move(description), std::move(setup)});
  }
};

// Argument helpers: each throws pf::Error with a message naming the option.
Vec3 parse_vec3(const std::string& text, const std::string& option);
void parse_size(const std::string& text, const std::string& option, int* w, int* h);
std::vector<double> parse_list(const std::string& text, const std::string& option, size_t count);
// "X0,X1,Y0,Y1" with X0 < X1 and Y0 < Y1 (plan's and eval's --stage).
Stage parse_stage(const std::string& text, const std::string& option);

}  // namespace pf::cli
