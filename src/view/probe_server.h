#pragma once
// `probefield serve`: a local HTTP server (cpp-httplib) bound to 127.0.0.1 only. GET / answers the
// viewer page (live mode: its probes come from here), GET /probe?x=..&y=..&z=..&w=.. a predicted probe
// as PNG (or EXR with &format=exr), computed exactly as `probefield probe` does (predict_probe, the
// capture's projection, the field's default spp, seed 0). A bad query is answered with 400 and a
// one-line reason; any failure inside a request with 500; the server keeps running.
#include <atomic>
#include <memory>
#include <string>

#include "field/field_factory.h"
#include "view/probe_query.h"

namespace httplib {
class Server;
}

namespace pf {

struct ProbeAnswer {
  int status = 200;
  std::string content_type;  // image/png, image/x-exr, or text/plain for errors
  std::string body;
};

class ProbeServer {
 public:
  ProbeServer(std::shared_ptr<const OpenedField> field, std::string page_html);
  ~ProbeServer();
  ProbeServer(const ProbeServer&) = delete;
  ProbeServer& operator=(const ProbeServer&) = delete;

  // Binds 127.0.0.1:port (0: a free port) and returns the port; throws pf::Error when it cannot.
  int bind(int port);
  // Serves until stop() (from any thread, or a signal handler).
  void run();
  void stop();

  // The /probe answer for a parsed query string, without the network (for tests and the bench).
  ProbeAnswer answer(const std::multimap<std::string, std::string>& params) const;
  uint64_t requests() const { return requests_.load(); }

 private:
  std::shared_ptr<const OpenedField> field_;
  std::string page_;
  std::unique_ptr<httplib::Server> http_;
  mutable std::atomic<uint64_t> requests_{0};
};

}  // namespace pf
