"""probefield: non-uniform illumination fields from HDR light probe sequences.

    import probefield
    f = probefield.load("capture/manifest.json", field="uniform")
    L = f.Li(points, directions)            # (N, 3) float64 -> (N, 3) float32, parallel, GIL released
    img = f.probe(at=(0, 0, 0))             # (H, W, 3) float32, as `probefield probe` writes it
    scores = f.eval("heldout.json")         # the `probefield eval --json` document
    nf = probefield.build("capture/manifest.json", "field.pfield")   # as `probefield build`
    nf.lights()                             # `probefield lights --json`'s lights, as dicts

Errors raise probefield.Error with the CLI's one-line message.
"""
from ._core import Error, Field, build, lights, load, pixel_directions, _set_log_level

__all__ = ["Error", "Field", "build", "lights", "load", "probe", "eval", "pixel_directions", "set_log_level"]


def _as_field(source, field="", probe=""):
    if isinstance(source, Field):
        return source
    return load(str(source), field=field, probe=probe)


def probe(source, at, size=None, spp=0, seed=0, field="", probe_id=""):
    """The probe image (H, W, 3) float32 that `source` (a Field, or a path opened with `field`)
    predicts at position `at` (the capture's units). size=(width, height) defaults to the probes'."""
    return _as_field(source, field, probe_id).probe(at=at, size=size, spp=spp, seed=seed)


def eval(source, heldout, spp=0, field="", probe_id=""):  # noqa: A001 - the CLI's verb
    """Scores the held-out probes of `heldout` (a manifest with images); returns the same dict that
    `probefield eval --json` prints: {"probes": [...], "mean": {...}, "irradiance": {...}}."""
    return _as_field(source, field, probe_id).eval(str(heldout), spp=spp)


def set_log_level(level):
    """spdlog level for the library's messages on standard error: trace, debug, info, warn, error, off."""
    _set_log_level(level)
