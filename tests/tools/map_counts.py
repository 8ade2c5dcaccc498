#!/usr/bin/env python3
"""Independent reference for the Rust map loader: cell counts of a ROS map_server map.

Usage: python3 tests/tools/map_counts.py MAP.yaml
Prints one JSON object: {"width", "height", "free", "occupied", "unknown", "other"}.

Written from the map_server rules (ROS 1 map_server image_loader.cpp and Nav2
nav2_map_server map_io.cpp), not from the Rust code, using Pillow and PyYAML:

  * image path relative to the YAML's folder; an absolute path that does not
    exist falls back to the file of the same name beside the YAML;
  * shade = mean of R, G, B (grey counts three times) / max value (255, or
    65535 for 16-bit); in trinary mode alpha is averaged in as a fourth channel;
  * p = 1 - shade (p = shade when negate), computed as (max*n - sum) / (max*n);
  * trinary: p > occupied_thresh -> 100, p < free_thresh -> 0, else -1;
    scale: translucent -> -1, between thresholds -> rint(100 * ratio);
    raw: round(shade * 255) if 0..100 else -1.

Needs: pip install pillow pyyaml
"""

import collections
import json
import math
import os
import sys

try:
    import yaml
    from PIL import Image
except ImportError as error:  # the Rust test turns this into a failure with this hint
    sys.stderr.write(f"map_counts.py: {error}; run: pip install pillow pyyaml\n")
    sys.exit(3)


def resolve_image(yaml_path, image):
    folder = os.path.dirname(os.path.abspath(yaml_path))
    if not os.path.isabs(image):
        return os.path.join(folder, image)
    if os.path.exists(image):
        return image
    return os.path.join(folder, os.path.basename(image))


def pixel_histogram(img):
    """Returns ({(colour_values, alpha_or_None): pixel_count}, max_value)."""
    if img.mode == "P":
        img = img.convert("RGBA" if "transparency" in img.info else "RGB")
    if img.mode == "1":
        img = img.convert("L")
    mode = img.mode
    if mode in ("L", "LA", "RGB", "RGBA"):
        max_value = 255
    elif mode.startswith("I"):
        max_value = 65535
    else:
        raise SystemExit(f"map_counts.py: unsupported Pillow mode {mode}")
    has_alpha = mode in ("LA", "RGBA")
    colour = len(img.getbands()) - (1 if has_alpha else 0)
    # Pillow 12.1 added get_flattened_data and deprecated getdata
    flat = img.get_flattened_data() if hasattr(img, "get_flattened_data") else img.getdata()
    histogram = {}
    for value, n in collections.Counter(flat).items():
        if not isinstance(value, tuple):
            value = (value,)
        key = (value[:colour], value[colour] if has_alpha else None)
        histogram[key] = histogram.get(key, 0) + n
    return histogram, max_value


def classify(colour, alpha, max_value, meta):
    mode = str(meta.get("mode", "trinary")).lower()
    negate = bool(meta["negate"])
    occ_t = float(meta["occupied_thresh"])
    free_t = float(meta["free_thresh"])
    if len(colour) == 1:  # map_server (via ImageMagick) reads grey as R = G = B
        colour = colour * 3
    total = sum(colour)
    full = max_value * len(colour)
    if mode == "raw":
        value = math.floor(total / full * 255 + 0.5)
        return value if 0 <= value <= 100 else -1
    if mode == "trinary" and alpha is not None:
        total += alpha
        full += max_value
    if mode == "scale" and alpha is not None and alpha != max_value:
        return -1
    p = (total if negate else full - total) / full
    if p > occ_t:
        return 100
    if p < free_t:
        return 0
    if mode == "trinary":
        return -1
    return round((p - free_t) / (occ_t - free_t) * 100)  # Python rounds ties to even, like rint


def main():
    if len(sys.argv) != 2:
        raise SystemExit("usage: map_counts.py MAP.yaml")
    yaml_path = sys.argv[1]
    with open(yaml_path, encoding="utf-8") as f:
        meta = yaml.safe_load(f)
    with Image.open(resolve_image(yaml_path, meta["image"])) as img:
        counts = {"free": 0, "occupied": 0, "unknown": 0, "other": 0}
        histogram, max_value = pixel_histogram(img)
        for (colour, alpha), n in histogram.items():
            value = classify(colour, alpha, max_value, meta)
            key = {0: "free", 100: "occupied", -1: "unknown"}.get(value, "other")
            counts[key] += n
        print(json.dumps({"width": img.width, "height": img.height, **counts}))


if __name__ == "__main__":
    main()
