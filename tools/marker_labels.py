"""Finds the current-pose markers' labels in a screenshot of an odolab XY view.

Every current pose (GT, ODO, E1, E2, E3) and the E2 → E3 arrow is drawn with a label beside it,
logged on the marker's timelines and queried like the marker (latest at the cursor), and rerun
draws a label as a light grey box (239, 239, 239) with the text in the marker's colour (the web
viewer's light theme; the native viewer's dark theme draws it (22, 22, 22) on black). The paths
are thin lines in the same colours but never make such a box, and a marker itself can sit
under another one (GT under ODO at the start), so the labels — placed where no two cover each
other — are what tells which markers are on screen, and how many of each.

Usage as a tool: marker_labels.py SHOT.png [...]   prints the labels found in each shot."""
import sys

import numpy as np
from PIL import Image

# The tracks' colours (src/viz/style.rs), also those of their paths (tests/python/viewer_check.py).
TRACK_COLOURS = {
    "GT": (255, 167, 38),
    "ODO": (66, 165, 245),
    "E1": (171, 71, 188),
    "E2": (102, 187, 106),
    "E3": (239, 83, 80),
}
# Every labelled marker: the tracks' and the E2 → E3 arrow in its teal.
COLOURS = {**TRACK_COLOURS, "E3 − E2": (0, 150, 136)}
# The views' other labels (src/viz/reference.rs): the axes of {0} and of the world, the vectors
# t and R·t. Told apart from the markers' so that x₀'s red, whose blend with the grey box passes
# near E3's red, is not counted as E3. (The grid's numbers are grey: no colour at all, see
# `text_colour`.)
OTHER_LABEL_COLOURS = {
    "x₀": (230, 40, 40),
    "y₀": (40, 200, 40),
    "x_W": (150, 45, 45),
    "y_W": (45, 130, 45),
    "t": (250, 220, 80),
    "R·t": (77, 208, 225),
}
# Label box colour by the view's background: light theme (web viewer), dark theme (native).
LABEL_BACKGROUNDS = {(255, 255, 255): (239, 239, 239), (0, 0, 0): (22, 22, 22)}


def find_labels(png, region=(0.0, 0.06, 0.6, 0.95)):
    """The labels in `region` (fractions left, top, right, bottom of the image: by default the
    2D view of tab 4), as a list of (name, (x, y) centre in pixels, text pixels)."""
    from scipy import ndimage  # here: the colours above are used without scipy too
    img = np.asarray(Image.open(png).convert("RGB")).astype(float)
    h, w, _ = img.shape
    left, top, right, bottom = region
    x0, y0 = int(left * w), int(top * h)
    view = img[y0:int(bottom * h), x0:int(right * w)]
    background = np.array(label_background(view))
    grey = np.all(np.abs(view - background) <= 1, axis=-1)
    # A label box is grey with holes where its text is: close the holes, then take the blobs.
    boxes, count = ndimage.label(ndimage.binary_closing(grey, iterations=3))
    found = []
    for index, (ys, xs) in enumerate(ndimage.find_objects(boxes), start=1):
        height, width = ys.stop - ys.start, xs.stop - xs.start
        if not (12 <= height <= 40 and 18 <= width <= 300):
            continue
        if grey[ys, xs].mean() < 0.4:
            continue
        # Only the box itself: a path may run past it inside its bounding rectangle.
        inside = boxes[ys, xs] == index
        name, text_pixels = text_colour(view[ys, xs][inside], background)
        if name is not None:
            centre = (x0 + (xs.start + xs.stop) // 2, y0 + (ys.start + ys.stop) // 2)
            found.append((name, centre, text_pixels))
    return found


# Pixels of a label's text within CORE_DISTANCE of its exact colour; even "GT" has more than 15.
MIN_CORE_PIXELS = 8
CORE_DISTANCE = 25


def label_background(view):
    """The label box colour for the theme of `view`, told by the colour most of it has."""
    colours, counts = np.unique(view.reshape(-1, 3).astype(int), axis=0, return_counts=True)
    dominant = tuple(int(v) for v in colours[counts.argmax()])
    if dominant not in LABEL_BACKGROUNDS:
        raise ValueError(f"not an odolab XY view: its background is {dominant}, expected white "
                         "(web viewer) or black (native viewer)")
    return LABEL_BACKGROUNDS[dominant]


def text_colour(box, background):
    """The track whose colour the text in `box` (its pixels) is written in, and how many pixels
    say so.

    Anti-aliased text blends the colour with the grey background; what tells the colour is the
    strokes' middles, the pixels close to the colour itself."""
    pixels = box.reshape(-1, 3)
    # Only coloured pixels: not the box, nor grey text and lines (the grid's) seen through it.
    chroma = pixels.max(axis=1) - pixels.min(axis=1)
    pixels = pixels[(np.abs(pixels - background).max(axis=1) > 25) & (chroma > 40)]
    if len(pixels) == 0:
        return None, 0
    # The strokes' middles are the colour itself; the axes' labels are other shades (x₀'s red
    # is 59 away from E3's), whose anti-aliased edges may blend through this colour's line.
    cores = {
        name: int(np.sum(np.linalg.norm(pixels - np.array(colour), axis=1) < CORE_DISTANCE))
        for name, colour in {**COLOURS, **OTHER_LABEL_COLOURS}.items()
    }
    ranked = sorted(cores.items(), key=lambda kv: -kv[1])
    (best, n), (_, second) = ranked[0], ranked[1]
    if best in COLOURS and n >= MIN_CORE_PIXELS and n >= 2 * second:
        return best, n
    return None, 0


if __name__ == "__main__":
    for shot in sys.argv[1:]:
        print(shot, [(name, centre, n) for name, centre, n in find_labels(shot)])
