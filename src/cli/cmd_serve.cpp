// probefield serve FIELD.pfield [--port N] [--heldout HELD.json]: the live viewer and GET /probe.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <csignal>
#include <cstdio>

#include "cli/command.h"
#include "core/error.h"
#include "view/probe_server.h"
#include "view/viewer_page.h"

namespace pf::cli {
namespace {

struct ServeArgs {
  std::string source, heldout;
  int port = 8017;
};

ProbeServer* g_server = nullptr;
// stop() only flips an atomic and shuts the listening socket: safe from a signal handler.
extern "C" void on_signal(int) {
  if (g_server) g_server->stop();
}

int run_serve(const ServeArgs& a) {
  auto opened = std::make_shared<OpenedField>(open_field(a.source, FieldRequest{default_field_for(a.source), ""}));
  std::optional<Manifest> held;
  if (!a.heldout.empty()) held = load_manifest(a.heldout, ManifestKind::Positions);
  ViewerOptions vo;
  vo.live = true;
  ProbeServer server(opened, viewer_html(a.source, *opened, held ? &*held : nullptr, vo));
  int port = server.bind(a.port);
  g_server = &server;
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  // The first line of standard output says where to go (tests read the port from it with --port 0).
  fmt::print("serving {} on http://127.0.0.1:{}/ (Ctrl-C stops)\n", a.source, port);
  std::fflush(stdout);
  server.run();
  g_server = nullptr;
  spdlog::info("serve: stopped after {} probe requests", server.requests());
  return 0;
}

Registrar register_serve("serve", "serve the live viewer and GET /probe?x=..&y=..&z=..&w=.. on 127.0.0.1 (PNG, or EXR with &format=exr)",
              [](CLI::App& sub) -> Runner {
                auto a = std::make_shared<ServeArgs>();
                sub.add_option("source", a->source, "field (.pfield) or capture manifest (.json)")->required();
                sub.add_option("--port", a->port, "TCP port on 127.0.0.1 (default 8017; 0: any free port)")
                    ->check(CLI::Range(0, 65535));
                sub.add_option("--heldout", a->heldout, "held-out positions (manifest JSON) to show in the page");
                return [a] { return run_serve(*a); };
              });

}  // namespace
}  // namespace pf::cli
