#include "view/probe_server.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstring>
#include <thread>

#include "core/error.h"
#include "eval/probe_prediction.h"
#include "io/image_io.h"
#include "testing/testing.h"

namespace pf {
namespace {

// A small analytic capture (sky brighter than ground, a colour gradient around Z) as a uniform field.
std::shared_ptr<const OpenedField> small_field(const testing::TempDir& dir) {
  std::vector<Vec3> pos;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) pos.push_back({100.0 * i, 100.0 * j, 0});
  auto manifest = testing::write_analytic_capture(dir.path(), pos, 32, 16, [](const Vec3& p, const Vec3& w) {
    return Rgb(float(1 + w.z + 0.001 * p.x), float(1 + 0.5 * w.x), float(1.5 - w.y));
  });
  return std::make_shared<OpenedField>(open_field(manifest, FieldRequest{"uniform", ""}));
}

struct HttpReply {
  int status = 0;
  std::string headers, body;
};

// A plain HTTP/1.0 GET over a loopback socket (the tests do not include httplib.h, whose flags must
// match the Debian library's build).
HttpReply http_get(int port, const std::string& path) {
  int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  HttpReply r;
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) return close(fd), r;
  std::string req = "GET " + path + " HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n";
  if (send(fd, req.data(), req.size(), 0) != ssize_t(req.size())) return close(fd), r;
  std::string all;
  char buf[4096];
  for (ssize_t n; (n = recv(fd, buf, sizeof buf, 0)) > 0;) all.append(buf, size_t(n));
  close(fd);
  size_t split = all.find("\r\n\r\n");
  if (all.rfind("HTTP/1.", 0) != 0 || split == std::string::npos) return r;
  r.status = std::stoi(all.substr(9, 3));
  r.headers = all.substr(0, split);
  r.body = all.substr(split + 4);
  return r;
}

TEST(ProbeServer, ExrAnswerIsPredictProbeBitForBit) {
  testing::TempDir dir;
  auto field = small_field(dir);
  ProbeServer server(field, "<html></html>");
  ProbeAnswer a = server.answer({{"x", "40"}, {"y", "130"}, {"z", "25"}, {"w", "32"}, {"format", "exr"}});
  ASSERT_EQ(a.status, 200) << a.body;
  EXPECT_EQ(a.content_type, "image/x-exr");
  testing::TempDir out;
  {
    std::FILE* f = std::fopen((out / "a.exr").c_str(), "wb");
    std::fwrite(a.body.data(), 1, a.body.size(), f);
    std::fclose(f);
  }
  Image got = read_image(out / "a.exr");
  Image want = predict_probe(*field->field, {40, 130, 25}, SphereMap(Projection::Equirect, 32, 16));
  ASSERT_EQ(got.width, 32);
  ASSERT_EQ(got.height, 16);
  EXPECT_EQ(std::memcmp(got.pixels.data(), want.pixels.data(), want.size() * sizeof(Rgb)), 0);
}

TEST(ProbeServer, BadQueriesAre400WithOneLine) {
  testing::TempDir dir;
  ProbeServer server(small_field(dir), "");
  ProbeAnswer a = server.answer({{"x", "1"}, {"y", "nan"}, {"z", "0"}});
  EXPECT_EQ(a.status, 400);
  EXPECT_EQ(a.body.find('\n'), a.body.size() - 1) << a.body;
  EXPECT_NE(a.body.find("y:"), std::string::npos) << a.body;
}

TEST(ProbeServer, ServesOnLoopbackAndStops) {
  testing::TempDir dir;
  ProbeServer server(small_field(dir), "<html>viewer</html>");
  int port = server.bind(0);
  ASSERT_GT(port, 0);
  std::thread t([&] { server.run(); });
  HttpReply page = http_get(port, "/");
  EXPECT_EQ(page.status, 200);
  EXPECT_EQ(page.body, "<html>viewer</html>");
  HttpReply png = http_get(port, "/probe?x=50&y=50&z=10&w=16");
  EXPECT_EQ(png.status, 200);
  EXPECT_NE(png.headers.find("Content-Type: image/png"), std::string::npos) << png.headers;
  EXPECT_EQ(png.body.substr(1, 3), "PNG");
  HttpReply bad = http_get(port, "/probe?x=50&y=50");
  EXPECT_EQ(bad.status, 400);
  EXPECT_NE(bad.body.find("missing parameter z"), std::string::npos) << bad.body;
  EXPECT_EQ(http_get(port, "/nothing").status, 404);
  // A second server cannot take the same port: a clear error, not a crash.
  ProbeServer other(small_field(dir), "");
  EXPECT_THROW(other.bind(port), Error);
  server.stop();
  t.join();
  EXPECT_EQ(server.requests(), 2u);
}

}  // namespace
}  // namespace pf
