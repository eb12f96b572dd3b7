"""`probefield view` and `probefield serve` on the Blender data set, in a real browser (headless
Chromium over the DevTools protocol, python/tests/cdp.py): the page loads without console messages,
its 3-D canvas is not blank, clicking a light selects its table row and back, dragging the marker
changes the predicted panorama; the server answers exactly as `probefield probe`, refuses bad
queries with 400, survives 1000 requests with flat memory, and stops cleanly."""
import json
import re
import signal
import subprocess
import time
import urllib.error
import urllib.request

import numpy as np
import pytest

from cdp import Browser
from conftest import read_exr, require_data
from test_report import Refs


def read_png(path):
    import OpenImageIO as oiio
    buf = oiio.ImageBuf(str(path))
    assert not buf.has_error, buf.geterror()
    return np.asarray(buf.get_pixels(oiio.UINT8))


@pytest.fixture(scope="module")
def view_page(tmp_path_factory, two_lights_pfield, cli):
    d = require_data("two_lights")
    out = tmp_path_factory.mktemp("view") / "view.html"
    r = subprocess.run([cli, "view", two_lights_pfield, "--heldout", d / "heldout.json", "-o", out],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return out


def scene_data(text):
    m = re.search(r'<script id="scene-data" type="application/json">(.*?)</script>', text, re.S)
    return json.loads(m.group(1).replace("<\\/", "</"))


def test_view_page_is_self_contained_and_small(view_page, two_lights_pfield):
    import probefield
    text = view_page.read_text()
    assert len(text.encode()) < 20e6
    p = Refs()
    p.feed(text)
    assert [r for r in p.refs if not r[2].startswith(("data:", "#"))] == []
    assert "connect-src 'none'" in text  # a static page may not fetch anything
    doc = scene_data(text)
    assert len(doc["probes"]) == 49 and len(doc["heldout"]) == 8
    lights = probefield.lights(two_lights_pfield)
    assert len(doc["lights"]) == len(lights)
    assert doc["mesh"] is not None and len(doc["mesh"]["triangles"]) % 3 == 0
    g = doc["probe_view"]["grid"]
    assert (g["nu"], g["nv"], g["nh"], g["spp"]) == (9, 9, 3, 4)
    assert doc["probe_view"]["h"][1] > 0  # heights above the capture plane, below the lights
    assert doc["probe_view"]["h"][1] < min(l["height"] for l in doc["lights"])


def test_view_grid_node_is_the_clis_probe(view_page, two_lights_pfield, run_cli, tmp_path):
    """A grid node decodes (RGB9E5) to what `probefield probe` writes at its position."""
    import base64
    doc = scene_data(view_page.read_text())
    v, g, pl = doc["probe_view"], doc["probe_view"]["grid"], doc["plane"]
    iu, iv, ih = 2, 6, 1
    u = g["u"][0] + (g["u"][1] - g["u"][0]) * iu / (g["nu"] - 1)
    w = g["v"][0] + (g["v"][1] - g["v"][0]) * iv / (g["nv"] - 1)
    h = g["h"][0] + (g["h"][1] - g["h"][0]) * ih / (g["nh"] - 1)
    pos = np.array(pl["origin"]) + u * np.array(pl["e1"]) + w * np.array(pl["e2"]) + h * np.array(pl["normal"])
    run_cli("probe", two_lights_pfield, "--at", ",".join(f"{c:.17g}" for c in pos), "--size",
            f"{v['width']}x{v['height']}", "--spp", str(g["spp"]), "-o", tmp_path / "node.exr")
    want = read_exr(tmp_path / "node.exr")
    words = np.frombuffer(base64.b64decode(g["rgb9e5"]), dtype="<u4")
    px = v["width"] * v["height"]
    node = words[((ih * g["nv"] + iv) * g["nu"] + iu) * px:][:px]
    scale = np.ldexp(1.0, (node >> 27).astype(int) - 24)
    got = np.stack([(node & 511) * scale, ((node >> 9) & 511) * scale, ((node >> 18) & 511) * scale], -1)
    got = got.reshape(v["height"], v["width"], 3)
    # RGB9E5 keeps 9 bits of the largest channel: within 1/256 of each pixel's brightest channel.
    tol = want.max(axis=-1, keepdims=True) / 256 + 1e-12
    assert np.all(np.abs(got - want) <= tol)


def canvas_stats(browser, tmp_path, name):
    rect = browser.eval("(() => { const r = document.getElementById('scene').getBoundingClientRect();"
                        " return {x: r.left, y: r.top, width: r.width, height: r.height}; })()")
    px = read_png(browser.screenshot(tmp_path / name, clip=rect)).astype(float) / 255
    return px[..., :3]


def panorama_pixels(browser):
    return browser.eval("(() => { const c = document.getElementById('panorama');"
                        " return Array.from(c.getContext('2d').getImageData(0, 0, c.width, c.height).data); })()")


def check_interactions(browser):
    """Light <-> row selection both ways, and dragging the marker changes the panorama."""
    api = "window.probefieldViewer"
    n = browser.eval("document.querySelectorAll('#lights-table tbody tr').length")
    assert n >= 2
    assert browser.eval(f"{api}.selectedLight()") == -1
    for i in (1, 0):
        p = browser.eval(f"{api}.lightScreenPosition({i})")
        browser.click(p["x"], p["y"])
        assert browser.eval(f"{api}.selectedLight()") == i
        assert browser.eval("Array.from(document.querySelectorAll('#lights-table tbody tr.selected'))"
                            ".map(r => Number(r.dataset.light))") == [i]
    r = browser.eval("(() => { const r = document.querySelector('#lights-table tbody tr[data-light=\"1\"]')"
                     ".getBoundingClientRect(); return {x: r.left + 5, y: r.top + r.height / 2}; })()")
    browser.click(r["x"], r["y"])
    assert browser.eval(f"{api}.selectedLight()") == 1

    before_pixels, before_marker = panorama_pixels(browser), browser.eval(f"{api}.marker()")
    updates = int(browser.eval("document.getElementById('panorama').dataset.updates"))
    m = browser.eval(f"{api}.markerScreenPosition()")
    browser.drag(m["x"], m["y"], m["x"] + 90, m["y"] + 40)
    browser.wait_for(f"Number(document.getElementById('panorama').dataset.updates) > {updates}")
    time.sleep(0.3)  # a live page may have one more request in flight
    browser.wait_for("true")
    after_marker = browser.eval(f"{api}.marker()")
    assert abs(after_marker["u"] - before_marker["u"]) + abs(after_marker["v"] - before_marker["v"]) > 1.0
    assert after_marker["h"] == pytest.approx(before_marker["h"])  # a drag keeps the height
    after_pixels = panorama_pixels(browser)
    diff = np.abs(np.array(after_pixels, float) - np.array(before_pixels, float))
    assert diff.mean() > 0.2, diff.mean()


def test_view_page_in_chromium(view_page, tmp_path):
    b = Browser(tmp_path / "profile")
    try:
        b.goto(view_page.as_uri())
        b.wait_for("document.body.dataset.viewer === 'ready'", timeout=240)
        assert b.eval("window.probefieldViewer.mode") == "grid"
        px = canvas_stats(b, tmp_path, "canvas.png")
        # Not blank: the background alone has no variance; the mesh, plane, probes and lights do.
        assert px.std() > 0.05, px.std()
        background = np.array([0x1b, 0x1d, 0x22]) / 255
        assert (np.abs(px - background).max(axis=-1) > 0.1).mean() > 0.05
        pano = np.array(panorama_pixels(b), float).reshape(-1, 4)[:, :3]
        assert pano.std() > 5  # the predicted probe shows the room, not one flat colour
        check_interactions(b)
        assert b.console == []
    finally:
        b.close()


def test_view_page_draws_extent_and_normal_when_the_lights_have_them(view_page, tmp_path):
    """Lights with "extent" and "normal" (issue [7]'s `lights --json`) are drawn as their polygon with
    that normal turned toward the stage; lights without them as discs facing the capture plane."""
    text = view_page.read_text()
    doc = scene_data(text)
    for l in doc["lights"]:  # as a field written before lights had extents: discs
        l.pop("extent", None)
        l.pop("normal", None)
    x, y, z = doc["lights"][0]["position"]
    doc["lights"][0]["extent"] = [[x - 30, y - 20, z], [x + 30, y - 20, z + 10], [x + 30, y + 20, z + 10],
                                  [x - 30, y + 20, z]]
    doc["lights"][0]["normal"] = [0.0, 0.6, 0.8]  # pointing away from the stage: drawn flipped
    page = tmp_path / "extent.html"
    start = text.index('<script id="scene-data" type="application/json">')
    end = text.index("</script>", start)
    blob = json.dumps(doc).replace("</", "<\\/")
    page.write_text(text[:start] + '<script id="scene-data" type="application/json">' + blob + text[end:])
    b = Browser(tmp_path / "profile")
    try:
        b.goto(page.as_uri())
        b.wait_for("document.body.dataset.viewer === 'ready'", timeout=240)
        shapes = b.eval("window.probefieldViewer.lightShapes()")
        assert [s["shape"] for s in shapes] == ["extent"] + ["disc"] * (len(shapes) - 1)
        assert shapes[0]["normal"] == pytest.approx([0.0, -0.6, -0.8])
        for s in shapes[1:]:
            assert s["normal"] == pytest.approx([-c for c in doc["plane"]["normal"]])
        assert b.console == []
    finally:
        b.close()


# ---- probefield serve ----

class Server:
    def __init__(self, cli, source):
        self.proc = subprocess.Popen([cli, "serve", str(source), "--port", "0"], stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline()
        m = re.search(r"http://127\.0\.0\.1:(\d+)/", line)
        if not m:
            self.proc.kill()
            raise AssertionError(f"serve printed {line!r}; stderr: {self.proc.stderr.read()}")
        self.url = f"http://127.0.0.1:{m.group(1)}"

    def get(self, query):
        try:
            with urllib.request.urlopen(self.url + query, timeout=60) as r:
                return r.status, r.headers.get("Content-Type"), r.read()
        except urllib.error.HTTPError as e:
            return e.code, e.headers.get("Content-Type"), e.read()

    def rss_kb(self):
        for line in open(f"/proc/{self.proc.pid}/status"):
            if line.startswith("VmRSS:"):
                return int(line.split()[1])

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                return self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
                raise AssertionError("serve did not stop on SIGTERM")
        return self.proc.returncode


@pytest.fixture(scope="module")
def server(two_lights_pfield, cli):
    s = Server(cli, two_lights_pfield)
    yield s
    s.stop()


POSITIONS = [(0.0, 0.0, 0.0), (-123.4, 87.6, 35.0), (180.0, -210.0, 120.5)]


@pytest.mark.parametrize("pos", POSITIONS)
def test_serve_answers_equal_probefield_probe(server, run_cli, two_lights_pfield, tmp_path, pos):
    at = ",".join(repr(c) for c in pos)
    run_cli("probe", two_lights_pfield, "--at", at, "--size", "256x128", "-o", tmp_path / "cli.exr",
            "--png", tmp_path / "cli.png", "--exposure", "-1.5")
    q = f"/probe?x={pos[0]!r}&y={pos[1]!r}&z={pos[2]!r}&w=256"
    status, ctype, body = server.get(q + "&format=exr")
    assert status == 200 and ctype == "image/x-exr"
    (tmp_path / "srv.exr").write_bytes(body)
    got, want = read_exr(tmp_path / "srv.exr"), read_exr(tmp_path / "cli.exr")
    assert got.shape == (128, 256, 3)
    assert np.array_equal(got, want)  # bit for bit: the same predict_probe call
    status, ctype, body = server.get(q + "&exposure=-1.5")
    assert status == 200 and ctype == "image/png"
    (tmp_path / "srv.png").write_bytes(body)
    assert np.array_equal(read_png(tmp_path / "srv.png"), read_png(tmp_path / "cli.png"))


BAD = ["/probe", "/probe?x=1&y=2", "/probe?x=nan&y=0&z=0", "/probe?x=1&y=2&z=inf", "/probe?x=1&y=2&z=3&w=7",
       "/probe?x=1&y=2&z=3&w=100000", "/probe?x=1&y=2&z=3&format=gif", "/probe?x=1&y=2&z=3&spp=-4",
       "/probe?x=1&y=2&z=3&colour=red", "/probe?x=1&x=2&y=2&z=3", "/probe?x=%00&y=0&z=0",
       "/probe?x=1e400&y=0&z=0", "/probe?x=1&y=2&z=3&exposure=1e300"]


def test_serve_refuses_bad_queries(server):
    for q in BAD:
        status, ctype, body = server.get(q)
        assert status == 400, q
        assert ctype.startswith("text/plain")
        text = body.decode()
        assert text.count("\n") == 1 and text.endswith("\n") and len(text) < 200, (q, text)
    assert server.get("/probe?x=0&y=0&z=0&w=16")[0] == 200  # still serving


def test_serve_survives_1000_requests_with_flat_memory(server):
    good = "/probe?x={:.1f}&y={:.1f}&z=20&w=64"
    for i in range(100):  # warm-up: allocator pools, thread pool, TBB workers
        server.get(good.format(i % 50 * 10 - 250, i % 7 * 70 - 210))
    rss0 = server.rss_kb()
    for i in range(1000):
        if i % 4 == 3:
            status = server.get(BAD[i % len(BAD)])[0]
            assert status == 400
        else:
            fmt = "&format=exr" if i % 8 == 1 else ""
            status = server.get(good.format(i % 50 * 10 - 250, i % 9 * 50 - 200) + fmt)[0]
            assert status == 200
    rss1 = server.rss_kb()
    assert server.proc.poll() is None
    # kB: a leaked 64x32 image per request (24 kB x 750 = 18 MB) would show.
    assert rss1 - rss0 < 8 * 1024, (rss0, rss1)


def test_served_page_uses_the_live_endpoint(server, tmp_path):
    status, ctype, body = server.get("/")
    assert status == 200 and ctype.startswith("text/html")
    assert "connect-src 'self'" in body.decode()
    b = Browser(tmp_path / "profile")
    try:
        b.goto(server.url + "/")
        b.wait_for("document.body.dataset.viewer === 'ready'", timeout=240)
        assert b.eval("window.probefieldViewer.mode") == "live"
        b.wait_for("Number(document.getElementById('panorama').dataset.updates) >= 1", timeout=30)
        check_interactions(b)
        assert b.console == []
    finally:
        b.close()


def test_serve_stops_cleanly_and_refuses_a_taken_port(cli, two_lights_pfield):
    s = Server(cli, two_lights_pfield)
    port = s.url.rsplit(":", 1)[1]
    r = subprocess.run([cli, "serve", two_lights_pfield, "--port", port], capture_output=True, text=True, timeout=120)
    assert r.returncode == 1 and "127.0.0.1:" + port in r.stderr
    assert len([l for l in r.stderr.splitlines() if l.startswith("error: ")]) == 1
    assert s.stop() == 0
