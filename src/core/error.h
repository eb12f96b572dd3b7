#pragma once
// One error type for every bad input: the message is the one line the CLI prints (it names the file
// and the problem), and the CLI turns it into exit code 1.
#include <stdexcept>
#include <string>

namespace pf {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace pf
