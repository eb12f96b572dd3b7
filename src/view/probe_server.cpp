#include "view/probe_server.h"

#include <httplib.h>
#include <spdlog/spdlog.h>

#include "core/error.h"
#include "eval/probe_prediction.h"
#include "io/image_bytes.h"

namespace pf {

ProbeServer::ProbeServer(std::shared_ptr<const OpenedField> field, std::string page_html)
    : field_(std::move(field)), page_(std::move(page_html)), http_(std::make_unique<httplib::Server>()) {
  if (!field_ || !field_->field) throw Error("serve: no field to answer with");
  // cpp-httplib's default sets SO_REUSEPORT, with which a second server binds the same port and the
  // kernel splits the requests between the two. SO_REUSEADDR alone still allows a restart while old
  // connections linger, and makes a taken port the clear error it should be.
  http_->set_socket_options([](socket_t sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
  });
  http_->set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr) {
    res.status = 500;
    res.set_content("internal error\n", "text/plain; charset=utf-8");
  });
  http_->Get("/", [this](const httplib::Request&, httplib::Response& res) {
    res.set_content(page_, "text/html; charset=utf-8");
  });
  http_->Get("/probe", [this](const httplib::Request& req, httplib::Response& res) {
    ProbeAnswer a = answer(req.params);
    res.status = a.status;
    res.set_header("Cache-Control", "no-store");
    res.set_content(std::move(a.body), a.content_type);
  });
}

ProbeServer::~ProbeServer() = default;

ProbeAnswer ProbeServer::answer(const std::multimap<std::string, std::string>& params) const {
  requests_.fetch_add(1);
  ProbeQueryResult parsed = parse_probe_query(params);
  if (!parsed.query) return {400, "text/plain; charset=utf-8", "bad query: " + parsed.error + "\n"};
  const ProbeQuery& q = *parsed.query;
  try {
    // As `probefield probe --at X,Y,Z --size WxH`: the capture's projection, square for angular maps.
    Projection proj = field_->capture ? field_->capture->map.projection() : Projection::Equirect;
    SphereMap map(proj, q.width, proj == Projection::Equirect ? q.width / 2 : q.width);
    PredictOptions opts;
    opts.spp = q.spp;
    opts.seed = q.seed;
    Image img = predict_probe(*field_->field, q.position, map, Mat3::identity(), opts);
    std::vector<uint8_t> bytes;
    if (q.format == ProbeQuery::Format::Exr)
      bytes = exr_bytes(img, {{"probefield:position", std::vector<float>{float(q.position.x), float(q.position.y),
                                                                          float(q.position.z)}},
                              {"probefield:units", field_->units},
                              {"probefield:projection", std::string(projection_name(proj))}});
    else
      bytes = png_bytes(img, q.exposure);
    return {200, q.format == ProbeQuery::Format::Exr ? "image/x-exr" : "image/png",
            std::string(bytes.begin(), bytes.end())};
  } catch (const std::exception& e) {
    spdlog::warn("serve: /probe failed: {}", e.what());
    return {500, "text/plain; charset=utf-8", std::string("probe failed: ") + e.what() + "\n"};
  }
}

int ProbeServer::bind(int port) {
  if (port < 0 || port > 65535) throw Error("serve: --port must be 0 to 65535, got " + std::to_string(port));
  // Loopback only: the server reads files the user chose and is never meant for other machines.
  int bound = port == 0 ? http_->bind_to_any_port("127.0.0.1") : (http_->bind_to_port("127.0.0.1", port) ? port : -1);
  if (bound <= 0) throw Error("serve: cannot listen on 127.0.0.1:" + std::to_string(port) + " (in use?)");
  return bound;
}

void ProbeServer::run() {
  if (!http_->listen_after_bind()) spdlog::debug("serve: listener stopped");
}

void ProbeServer::stop() { http_->stop(); }

}  // namespace pf
