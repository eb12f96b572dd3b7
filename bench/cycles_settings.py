"""The Cycles settings of the data README (render_stats.json), shared by the Blender scripts in bench/:
CPU, max 4 bounces (diffuse/glossy/transmission 4), caustics off, filter-glossy 0, no clamping, 1 px
box filter, adaptive sampling off, no denoising, Standard view transform, no dithering. Imported by
scripts run with `blender -b -P bench/SCRIPT.py`, which put this folder on sys.path."""


def apply(scene, spp, threads=0, seed=None):
    scene.render.engine = "CYCLES"
    c = scene.cycles
    c.device = "CPU"
    c.samples = spp
    if seed is not None:
        c.seed = seed
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.max_bounces = 4
    c.diffuse_bounces = c.glossy_bounces = c.transmission_bounces = 4
    c.caustics_reflective = False
    c.caustics_refractive = False
    c.blur_glossy = 0.0
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    c.pixel_filter_type = "BOX"
    c.filter_width = 1.0
    scene.view_settings.view_transform = "Standard"
    scene.render.dither_intensity = 0.0
    if threads > 0:
        scene.render.threads_mode = "FIXED"
        scene.render.threads = threads
