#!/usr/bin/python3
"""Writes configs/colormaps/paraview_presets.json: the colour maps users know from ParaView, in
ParaView's preset JSON format, for `transfer_function.colormap_name` (hv-render embeds the file).

    /usr/bin/python3 scripts/make_colormap_presets.py [OUT]

The matplotlib maps (Viridis, Inferno, Magma, Plasma, Cividis, Turbo) come from matplotlib's own
256-entry tables (CC0; Turbo: Apache-2.0, Google), sampled at x = i/255 as ParaView ships them.
The others are the control points ParaView defines (ParaView's ColorMaps.json, BSD-3-Clause).
"""
import json
import sys

import matplotlib

RAINBOW_UNIFORM = [
    0.0, 0.02, 0.3813, 0.9981,
    0.023809523809523808, 0.02000006, 0.424267768, 0.96906969,
    0.047619047619047616, 0.02, 0.467233763, 0.940033043,
    0.07142857142857142, 0.02, 0.5102, 0.911,
    0.09523809523809523, 0.02000006, 0.546401494, 0.872669438,
    0.11904761904761904, 0.02, 0.582600362, 0.83433295,
    0.14285714285714285, 0.02, 0.6188, 0.796,
    0.16666666666666666, 0.02000006, 0.652535156, 0.749802434,
    0.19047619047619047, 0.02, 0.686267004, 0.703599538,
    0.21428571428571427, 0.02, 0.72, 0.6574,
    0.23809523809523808, 0.02000006, 0.757035456, 0.603735359,
    0.2619047619047619, 0.02, 0.794067037, 0.55006613,
    0.2857142857142857, 0.02, 0.8311, 0.4964,
    0.30952380952380953, 0.021354336738172372, 0.8645368555261631, 0.4285579460761159,
    0.3333333333333333, 0.023312914349117714, 0.897999359924484, 0.36073871343115577,
    0.35714285714285715, 0.015976108242848862, 0.9310479513349017, 0.2925631815088092,
    0.38095238095238093, 0.27421074700988196, 0.952562960995083, 0.15356836602739213,
    0.40476190476190477, 0.4933546281681699, 0.9619038625309482, 0.11119493614749336,
    0.42857142857142855, 0.6439, 0.9773, 0.0469,
    0.4523809523809524, 0.762401813, 0.984669591, 0.034600153,
    0.47619047619047616, 0.880901185, 0.992033407, 0.022299877,
    0.5, 0.9995285432627147, 0.9995193706781492, 0.0134884641450013,
    0.5238095238095238, 0.999402998, 0.955036376, 0.079066628,
    0.5476190476190477, 0.9994, 0.910666223, 0.148134024,
    0.5714285714285714, 0.9994, 0.8663, 0.2172,
    0.5952380952380952, 0.999269665, 0.818035981, 0.217200652,
    0.6190476190476191, 0.999133332, 0.769766184, 0.2172,
    0.6428571428571429, 0.999, 0.7215, 0.2172,
    0.6666666666666666, 0.99913633, 0.673435546, 0.217200652,
    0.6904761904761905, 0.999266668, 0.625366186, 0.2172,
    0.7142857142857143, 0.9994, 0.5773, 0.2172,
    0.7380952380952381, 0.999402998, 0.521068455, 0.217200652,
    0.7619047619047619, 0.9994, 0.464832771, 0.2172,
    0.7857142857142857, 0.9994, 0.4086, 0.2172,
    0.8095238095238095, 0.9947599917687346, 0.33177297300202935, 0.2112309638520206,
    0.8333333333333334, 0.9867129505479589, 0.2595183410914934, 0.19012239549291934,
    0.8571428571428571, 0.9912458875646419, 0.14799417507952672, 0.21078892136920357,
    0.8809523809523809, 0.949903037, 0.116867171, 0.252900603,
    0.9047619047619048, 0.903199533, 0.078432949, 0.291800389,
    0.9285714285714286, 0.8565, 0.04, 0.3307,
    0.9523809523809523, 0.798902627, 0.04333345, 0.358434298,
    0.9761904761904762, 0.741299424, 0.0466667, 0.386166944,
    1.0, 0.6837, 0.05, 0.4139,
]


def sampled(name, cmap_name, space, creator, license_name):
    cmap = matplotlib.colormaps[cmap_name]
    points = []
    for i in range(256):
        r, g, b, _ = cmap(i / 255.0)
        points += [round(i / 255.0, 6), round(r, 6), round(g, 6), round(b, 6)]
    return {"Name": name, "ColorSpace": space, "Creator": creator, "License": license_name,
            "RGBPoints": points}


def presets():
    mpl = "Nathaniel J. Smith & Stefan van der Walt (matplotlib)"
    return [
        {"Name": "Cool to Warm", "ColorSpace": "Diverging", "Creator": "Kenneth Moreland",
         "RGBPoints": [0, 0.23137254902, 0.298039215686, 0.752941176471,
                       0.5, 0.865, 0.865, 0.865,
                       1, 0.705882352941, 0.0156862745098, 0.149019607843]},
        sampled("Viridis (matplotlib)", "viridis", "Diverging", mpl, "CC0"),
        sampled("Inferno (matplotlib)", "inferno", "Diverging", mpl, "CC0"),
        sampled("Magma (matplotlib)", "magma", "Diverging", mpl, "CC0"),
        sampled("Plasma (matplotlib)", "plasma", "Diverging", mpl, "CC0"),
        sampled("Cividis", "cividis", "RGB", "Jamie R. Nunez, Christopher R. Anderton, Ryan S. "
                "Renslow (matplotlib)", "CC0"),
        sampled("Turbo", "turbo", "RGB", "Anton Mikhailov (matplotlib)", "Apache-2.0"),
        {"Name": "Rainbow Uniform", "ColorSpace": "RGB", "Creator": "Colin Ware",
         "RGBPoints": RAINBOW_UNIFORM},
        {"Name": "Black-Body Radiation", "ColorSpace": "RGB",
         "RGBPoints": [0, 0, 0, 0, 0.4, 0.901960784314, 0, 0,
                       0.8, 0.901960784314, 0.901960784314, 0, 1, 1, 1, 1]},
        {"Name": "Jet", "ColorSpace": "RGB",
         "RGBPoints": [-1, 0, 0, 0.5625, -0.777778, 0, 0, 1, -0.269841, 0, 1, 1,
                       -0.015873, 0.5, 1, 0.5, 0.238095, 1, 1, 0, 0.746032, 1, 0, 0,
                       1, 0.5, 0, 0]},
        {"Name": "X Ray", "ColorSpace": "RGB", "RGBPoints": [0, 1, 1, 1, 1, 0, 0, 0]},
    ]


def format_preset(preset):
    # One control point (x, r, g, b) a line, so that a diff shows which point changed.
    lines = []
    for key, value in preset.items():
        if key == "RGBPoints":
            rows = [", ".join(json.dumps(v) for v in value[i:i + 4]) for i in range(0, len(value), 4)]
            lines.append('    "RGBPoints": [\n      ' + ",\n      ".join(rows) + "\n    ]")
        else:
            lines.append(f"    {json.dumps(key)}: {json.dumps(value)}")
    return "  {\n" + ",\n".join(lines) + "\n  }"


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "configs/colormaps/paraview_presets.json"
    text = "[\n" + ",\n".join(format_preset(p) for p in presets()) + "\n]"
    with open(out, "w") as f:
        f.write(text + "\n")
    print(f"{out}: {len(presets())} presets, {len(text)} bytes")


if __name__ == "__main__":
    main()
