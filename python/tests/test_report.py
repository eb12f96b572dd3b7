"""`probefield report` on the Blender data set: one self-contained page that headless Chromium opens
without console output, renders every plot, and shows a picture that is not blank."""
import html.parser
import json
import re
import shutil
import subprocess

import numpy as np
import pytest

import probefield
from conftest import skip_or_fail

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--enable-logging=stderr", "--v=0", "--virtual-time-budget=15000"]


def chromium():
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if not exe:
        skip_or_fail("chromium not installed: skipping the browser check (scripts/install-deps.sh installs it)")
    return exe


def run_chromium(page, profile, *args):
    r = subprocess.run([chromium(), *CHROMIUM_FLAGS, f"--user-data-dir={profile}", *args, page.as_uri()],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    # Every console message (console.log/warn/error and uncaught exceptions) is logged as CONSOLE.
    console = [l for l in r.stderr.splitlines() if ":CONSOLE" in l]
    return r.stdout, console


class Refs(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.refs, self.tags = [], []

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        for k, v in attrs:
            if k in ("src", "href", "data", "poster", "srcset") and v is not None:
                self.refs.append((tag, k, v))


@pytest.fixture(scope="module")
def report(tmp_path_factory, two_lights_pfield, cli):
    from conftest import require_data
    d = require_data("two_lights")
    out = tmp_path_factory.mktemp("report") / "report.html"
    r = subprocess.run([cli, "report", two_lights_pfield, "--heldout", d / "heldout.json",
                        "--whiteboard", d / "whiteboard.exr", "-o", out], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return d, out


def test_report_is_self_contained(report):
    _, out = report
    text = out.read_text()
    p = Refs()
    p.feed(text)
    external = [r for r in p.refs if not r[2].startswith(("data:", "#"))]
    assert external == [], external
    assert "link" not in p.tags and "iframe" not in p.tags
    imgs = re.findall(r'<img [^>]*src="data:image/png;base64,', text)
    # truth | nonuniform | uniform | single per held-out probe, plus the bounding mesh's texture and depth
    probes = re.findall(r'<img alt="h\d+ (truth|nonuniform|uniform|single)" src="data:image/png;base64,', text)
    assert len(probes) == 8 * 4
    assert 'alt="bounding mesh texture"' in text and 'alt="bounding mesh depth"' in text
    # the white board and each field's stage irradiance beside it
    stage = re.findall(r'<img alt="stage irradiance (board|nonuniform|uniform)"', text)
    assert stage == ["board", "nonuniform", "uniform"]
    assert len(imgs) == 8 * 4 + 2 + 3


def test_report_stage_irradiance_is_the_clis(report, run_cli, two_lights_pfield):
    """The section's numbers are `eval --whiteboard`'s at the same board size and directions, over the
    probes' bounding rectangle (the report's default extent); the field beats the uniform one."""
    d, out = report
    text = out.read_text()
    pos = [p["position"] for p in json.loads((d / "manifest.json").read_text())["probes"]]
    stage = ",".join(f"{v:g}" for v in (min(p[0] for p in pos), max(p[0] for p in pos),
                                           min(p[1] for p in pos), max(p[1] for p in pos)))
    shown = dict(re.findall(r"(nonuniform|uniform) &middot; error ([0-9.]+) \(noise", text))
    for field in ("nonuniform", "uniform"):
        cli = json.loads(run_cli("eval", two_lights_pfield, "--field", field, "--whiteboard", d / "whiteboard.exr",
                                 "--stage", stage, "--board-size", 64, "--board-spp", 512, "--json").stdout)
        assert shown[field] == f'{cli["stage_irradiance"]["error"]:.3f}', field
    assert float(shown["nonuniform"]) < float(shown["uniform"])


def test_report_eval_numbers_are_the_clis(report, run_cli, two_lights_pfield):
    d, out = report
    text = out.read_text()
    m = re.search(r'<script id="eval-json" type="application/json">(.*?)</script>', text, re.S)
    docs = json.loads(m.group(1).replace("<\\/", "</"))
    assert set(docs) == {"nonuniform", "uniform", "nearest", "single"}
    for field, doc in docs.items():
        cli = json.loads(run_cli("eval", two_lights_pfield, "--field", field, "--heldout", d / "heldout.json",
                                 "--json").stdout)
        assert doc == cli, field
    # The table shows the same means.
    assert f'{docs["uniform"]["mean"]["total"]:.4f}' in text


def test_report_opens_in_chromium(report, tmp_path):
    _, out = report
    dom, console = run_chromium(out, tmp_path / "profile1", "--dump-dom")
    assert console == []
    assert 'data-plots="done"' in dom  # every Vega-Lite plot rendered (the page sets it when all resolve)
    assert dom.count("<svg") >= 6  # capture, histogram, hull heights, per-probe errors, one per cluster
    shot = tmp_path / "shot.png"
    _, console = run_chromium(out, tmp_path / "profile2", "--window-size=1200,2400", f"--screenshot={shot}")
    assert console == []
    import OpenImageIO as oiio
    buf = oiio.ImageBuf(str(shot))
    px = np.asarray(buf.get_pixels(oiio.FLOAT))
    assert px.shape[0] == 2400 and px.shape[1] == 1200
    # Not blank: a white page has no variance; plots, text and probe images have plenty.
    assert px[..., :3].std() > 0.05
    # Coloured marks and images are present, not only black text on white.
    sat = px[..., :3].max(axis=-1) - px[..., :3].min(axis=-1)
    assert (sat > 0.2).mean() > 0.01


def test_report_errors_are_one_line(tmp_path, run_cli, two_lights):
    r = run_cli("report", tmp_path / "missing.json", "-o", tmp_path / "r.html", check=False)
    assert r.returncode == 1 and not (tmp_path / "r.html").exists()
    assert len([l for l in r.stderr.splitlines() if l.startswith("error: ")]) == 1
    r = run_cli("report", two_lights / "manifest.json", "--whiteboard", tmp_path / "none.exr",
                "-o", tmp_path / "r.html", check=False)
    assert r.returncode == 1 and "none.exr" in r.stderr and not (tmp_path / "r.html").exists()


def test_report_shows_the_direct_part(report, two_lights_pfield):
    _, out = report
    text = out.read_text()
    m = re.search(r'<script id="plots" type="application/json">(.*?)</script>', text, re.S)
    plots = json.loads(m.group(1).replace("<\\/", "</"))
    titles = [p["spec"].get("title", "") for p in plots]
    lights = probefield.lights(two_lights_pfield)
    assert any("energy histogram" in t for t in titles)
    assert any("hull area" in t for t in titles)
    assert sum(t.startswith("cluster ") for t in titles) == len(lights)
    # The hull curves reach their minimum at (or next to) each cluster's chosen height.
    hull = next(p["spec"] for p in plots if "hull area" in p["spec"].get("title", ""))
    rows = hull["data"]["values"]
    curves = [r for r in rows if r["kind"] == "curve"]
    chosen = [r for r in rows if r["kind"] == "chosen"]
    assert len(chosen) == len(lights)
    for c in chosen:
        pts = [r for r in curves if r["cluster"] == c["cluster"]]
        assert min(r["area"] for r in pts) >= 0.999 * c["area"] - 1e-9
    # Before decimation there are at least as many points as after.
    assert "lights-table" in text
    for p in plots:
        t = p["spec"].get("title", "")
        if t.startswith("cluster "):
            n = re.search(r"\((\d+) -> (\d+) points\)", t)
            assert int(n.group(1)) >= int(n.group(2))


def test_report_shows_the_bounding_mesh_when_the_library_has_it(report):
    from conftest import SOURCE_DIR
    _, out = report
    text = out.read_text()
    has_indirect = (SOURCE_DIR / "src" / "indirect" / "indirect_light.h").exists()
    assert ('alt="bounding mesh texture"' in text) == has_indirect
    if has_indirect:
        assert 'alt="bounding mesh depth"' in text and "Indirect light: the bounding mesh" in text
