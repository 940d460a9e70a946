"""Charts and tables of bench/speed_accuracy (system python: /usr/bin/python3, matplotlib Agg).

From the results document the driver writes (<docs>/<case>.json):
  <case>_pareto.png      error against time for every configuration, the Pareto front marked
  <case>_kdtree.png      the paper's Figure 5: load and render time against KD-tree size
  <case>_image_size.png  time against image size
  <case>_dataset_size.png time against dataset size
  <case>.md              the tables behind them and the default chosen from the front
From the sharp transfer function's document (<docs>/<case>_tf_sharp.json):
  <case>_tf_sharp.png    PSNR and visible share against time, point samples and pre-integration
  <case>_tf_sharp.md     its tables and the rule over both transfer functions
"""

import math
import os
import platform
import subprocess

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402

MIN_PSNR_DB = 40.0  # the accuracy a default must reach (issue 9)
# Every configuration passes 40 dB on the synthetic turbine, so the default is chosen with a
# second bar as well: at most this share of pixels visibly different (one 8-bit level).
MAX_VISIBLE_SHARE = 0.01
# Mean times within this fraction of the fastest passing configuration's are a tie: on the
# 2-core build machine the same configuration's mean moved by 5 to 10 % between runs (single
# points by up to 2x), so such a difference cannot pick a default. Accuracy breaks the tie: the
# highest worst-case PSNR over the result sets.
TIME_TIE = 0.10
POINT_TABLE = 1024  # the default table (DEFAULTS), through which point samples read the TF
DEFAULT_TOL = 1e-5  # sampling.tf_tolerance's default (DEFAULTS); results from before it lack it


def tol_of(settings):
    return settings.get("tol", DEFAULT_TOL)
CASE_ORDER = ("tiny", "small", "large")
ERROR_SWEEPS = ("default", "amr_sampling", "preintegration", "kd_leaf", "amr_storage")
METHOD_COLOURS = {"single": "tab:blue", "multi": "tab:orange", "reference": "tab:gray"}
SWEEP_MARKERS = {"default": "*", "amr_sampling": "o", "preintegration": "s", "kd_leaf": "^",
                 "amr_storage": "D"}


def machine_description():
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    text = f"{cpu}, {os.cpu_count()} cores"
    try:
        gpu = subprocess.run(["nvidia-smi", "--query-gpu=name", "--format=csv,noheader"],
                             stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                             timeout=20).stdout.strip()
        if gpu:
            text += ", GPU " + gpu.splitlines()[0]
    except (OSError, subprocess.SubprocessError):
        pass
    try:
        text += f", load average {os.getloadavg()[0]:.1f} at the end"
    except OSError:
        pass
    return text


def describe(config):
    s = config["settings"]
    parts = [config["method"]]
    parts.append(f"AMR {s['fine']:g}/{s['coarse']:g}")
    if s["preintegration"]:
        parts.append(f"preint {s['table']}")
        if tol_of(s) != DEFAULT_TOL:
            parts.append(f"tolerance {tol_of(s):g}")
    else:  # the table matters to point samples too (every method reads the TF through it)
        parts.append("point samples" + ("" if s["table"] == POINT_TABLE else f" ({s['table']} table)"))
    if config["method"] == "single":
        parts.append(f"leaf {s['leaf']}")
    if config.get("amr_storage"):
        parts.append(config["amr_storage"])
    return ", ".join(parts)


def configurations(doc):
    """Error points grouped over views: mean time per frame, RMSE from the mean squared error."""
    groups = {}
    for r in doc["results"]:
        if r["sweep"] not in ERROR_SWEEPS or "rmse" not in r:
            continue
        s = r["settings"]
        key = (r["method"], s["fine"], s["coarse"], s["preintegration"], s["table"], tol_of(s),
               s["leaf"] if r["method"] == "single" else 0, r.get("amr_storage"))
        groups.setdefault(key, []).append(r)
    configs = []
    for rows in groups.values():
        mse = sum(r["rmse"] ** 2 for r in rows) / len(rows)
        rmse = math.sqrt(mse)
        configs.append({
            "method": rows[0]["method"],
            "settings": rows[0]["settings"],
            "amr_storage": rows[0].get("amr_storage"),
            "sweeps": sorted({r["sweep"] for r in rows}),
            "views": len(rows),
            "ms": sum(r["render_ms"] for r in rows) / len(rows),
            "rmse": rmse,
            "psnr_db": 100.0 if rmse == 0 else min(100.0, 20 * math.log10(1 / rmse)),
            "visible_share": sum(r["visible_share"] for r in rows) / len(rows),
            "under_count_share": sum(r.get("under_count_share", 0.0) for r in rows) / len(rows),
            "bound_hits": sum(r["bound_hits"] for r in rows),
            "nan_pixels": sum(r["nan_pixels"] for r in rows),
        })
    # The Pareto front: no other configuration is both faster and more accurate.
    for c in configs:
        c["front"] = not any(o is not c and o["ms"] <= c["ms"] and o["psnr_db"] >= c["psnr_db"]
                             and (o["ms"] < c["ms"] or o["psnr_db"] > c["psnr_db"])
                             for o in configs)
    configs.sort(key=lambda c: c["ms"])
    return configs


def is_default(config, defaults):
    s = config["settings"]
    return (s["fine"] == defaults["fine"] and s["coarse"] == defaults["coarse"]
            and s["preintegration"] == defaults["preintegration"]
            and s["table"] == defaults["table"] and s["leaf"] == defaults["leaf"]
            and tol_of(s) == tol_of(defaults) and not config.get("amr_storage"))


def fastest_on_front(configs, max_visible=1.0):
    """The fastest configuration on the front that reaches MIN_PSNR_DB with at most
    `max_visible` of its pixels visibly different; None if there is none."""
    good = [c for c in configs if c["front"] and c["psnr_db"] >= MIN_PSNR_DB
            and c["visible_share"] <= max_visible]
    return min(good, key=lambda c: c["ms"]) if good else None


def choose_default(configs):
    """The default chosen from the front: the fastest front configuration at MIN_PSNR_DB and
    MAX_VISIBLE_SHARE; else the fastest at MIN_PSNR_DB; else the most accurate."""
    chosen = fastest_on_front(configs, MAX_VISIBLE_SHARE) or fastest_on_front(configs)
    if chosen is None and configs:
        chosen = max(configs, key=lambda c: c["psnr_db"])
    return chosen


def dominating(config, configs):
    """The configurations at least as fast and as accurate as `config` (one of them strictly),
    fastest first: empty when it is on the front."""
    return sorted((o for o in configs if o is not config and o["ms"] <= config["ms"]
                   and o["psnr_db"] >= config["psnr_db"]
                   and (o["ms"] < config["ms"] or o["psnr_db"] > config["psnr_db"])),
                  key=lambda o: o["ms"])


def pareto_chart(doc, configs, chosen, path):
    fig, ax = plt.subplots(figsize=(7.5, 4.8), dpi=100)
    for c in configs:
        marker = SWEEP_MARKERS.get(c["sweeps"][0], "o")
        ax.scatter(c["ms"], c["psnr_db"], color=METHOD_COLOURS[c["method"]], marker=marker,
                   s=90 if marker == "*" else 36, edgecolors="black" if c["front"] else "none",
                   linewidths=0.8, zorder=3)
    front = sorted((c for c in configs if c["front"]), key=lambda c: c["ms"])
    ax.step([c["ms"] for c in front], [c["psnr_db"] for c in front], where="post",
            color="black", linewidth=1, zorder=2, label="Pareto front")
    ax.axhline(MIN_PSNR_DB, color="tab:red", linestyle=":", linewidth=1, label=f"{MIN_PSNR_DB:g} dB")
    if chosen:
        ax.annotate("chosen from the front", (chosen["ms"], chosen["psnr_db"]),
                    textcoords="offset points",
                    xytext=(10, -18), arrowprops={"arrowstyle": "->"}, fontsize=8)
    for method, colour in METHOD_COLOURS.items():
        if method != "reference":
            ax.scatter([], [], color=colour, label=f"{method}-pass")
    for sweep, marker in SWEEP_MARKERS.items():
        if any(sweep in c["sweeps"] for c in configs):
            ax.scatter([], [], color="white", edgecolors="gray", marker=marker, label=sweep)
    ax.set_xscale("log")
    ax.set_xlabel("render time per frame (ms, median of frames, mean over views)")
    ax.set_ylabel("PSNR vs reference (dB, linear RGBA)")
    ax.set_title(f"Speed against accuracy: {doc['case']} case, {doc['device']}", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="lower right", ncol=2)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def kd_rows(doc):
    """Single-pass, view 0 and the others averaged, per KD leaf threshold: nodes, load, render."""
    rows = {}
    for r in doc["results"]:
        if r["method"] != "single" or r["sweep"] not in ("default", "kd_leaf"):
            continue
        rows.setdefault(r["settings"]["leaf"], []).append(r)
    out = []
    for leaf, rs in sorted(rows.items()):
        out.append({"leaf": leaf, "kd_nodes": rs[0].get("kd_nodes", 0),
                    "kd_bytes": rs[0].get("kd_bytes", 0),
                    "load_ms": sorted(r["load_ms"] for r in rs)[len(rs) // 2],
                    "render_ms": sum(r["render_ms"] for r in rs) / len(rs),
                    "psnr_db": sum(r.get("psnr_db", 0) for r in rs) / len(rs)})
    return out


def kd_chart(doc, rows, path):
    fig, ax = plt.subplots(figsize=(6.5, 4.2), dpi=100)
    nodes = [r["kd_nodes"] for r in rows]
    ax.plot(nodes, [r["render_ms"] for r in rows], "o-", color="tab:blue", label="render")
    ax.set_xscale("log")
    ax.set_xlabel("KD-tree size (nodes, stages 1 + 2)")
    ax.set_ylabel("single-pass render time per frame (ms)", color="tab:blue")
    for r in rows:
        ax.annotate(f"leaf {r['leaf']}", (r["kd_nodes"], r["render_ms"]), fontsize=7,
                    textcoords="offset points", xytext=(3, 5))
    ax2 = ax.twinx()
    ax2.plot(nodes, [r["load_ms"] for r in rows], "s--", color="tab:green", label="load")
    ax2.set_ylabel("step load time (ms)", color="tab:green")
    ax.set_title(f"Figure 5 rebuilt: {doc['case']} case, {doc['device']}", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def scaling_rows(doc, sweep_names, x_of):
    rows = {}
    for r in doc["results"]:
        if r["view"] != 0 or r["sweep"] not in sweep_names:
            continue
        s = r["settings"]
        if s["fine"] != doc["defaults"]["fine"] or s["table"] != doc["defaults"]["table"] or \
                s["leaf"] != doc["defaults"]["leaf"] or not s["preintegration"] or \
                s["coarse"] != doc["defaults"]["coarse"] or r.get("amr_storage") or \
                tol_of(s) != tol_of(doc["defaults"]):
            continue
        rows[(r["method"], x_of(r))] = r
    return rows


def scaling_chart(doc, rows, xlabel, title, path, xlog=True):
    fig, ax = plt.subplots(figsize=(6.0, 4.0), dpi=100)
    for method, colour in METHOD_COLOURS.items():
        pts = sorted((x, r["render_ms"]) for (m, x), r in rows.items() if m == method)
        if pts:
            ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-", color=colour,
                    label=f"{method}" + ("" if method == "reference" else "-pass"))
    if xlog:
        ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("render time per frame (ms)")
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def write_all(doc, docs):
    case = doc["case"]
    configs = configurations(doc)
    chosen = choose_default(configs)
    pareto_chart(doc, configs, chosen, docs / f"{case}_pareto.png")
    kd = kd_rows(doc)
    if kd:
        kd_chart(doc, kd, docs / f"{case}_kdtree.png")
    image_rows = scaling_rows(doc, ("default", "image_size", "reference"),
                              lambda r: r["size"] * r["size"])
    scaling_chart(doc, image_rows, "image size (pixels)",
                  f"Time against image size: {case} case, view 0, {doc['device']}",
                  docs / f"{case}_image_size.png")
    tets = {name: d["tets"] for name, d in doc["datasets"].items()}
    data_rows = {k: v for k, v in scaling_rows(
        doc, ("default", "dataset_size", "reference"), lambda r: tets[r["case"]]).items()
        if v["size"] == doc["results"][0]["size"]}
    scaling_chart(doc, data_rows, "dataset size (near-body tetrahedra)",
                  f"Time against dataset size at {doc['results'][0]['size']}^2, {doc['device']}",
                  docs / f"{case}_dataset_size.png")
    doc["chosen"] = chosen
    (docs / f"{case}.md").write_text(tables(doc, configs, chosen, kd, image_rows, data_rows))


def pct(x):
    return f"{100 * x:.2f} %"


def tables(doc, configs, chosen, kd, image_rows, data_rows):
    d = doc["datasets"][doc["case"]]
    lines = [
        f"# Speed against accuracy: the {doc['case']} case ({doc['device']})",
        "",
        f"Made by `{doc['command']}` on {doc['date']} ({doc['machine']}); "
        f"{doc['wall_s']:.0f} s in all. Field `{doc['field']}`; dataset: {d['cells']} near-body "
        f"cells ({d['tets']} tetrahedra), {d['amr_patches']} AMR patches on {d['amr_levels']} "
        f"levels, {d['bytes'] / 1e6:.1f} MB stored (base + step). Errors are against the "
        "reference method at the same view and size; times are medians of the frames of one "
        "point, averaged over the views. `visible` is the share of pixels whose sRGB colour over "
        "black or alpha differs by more than 1/255; `under` the share of covered pixels more "
        "than 0.02 more transparent than the reference (missed cells).",
        "",
        "## Configurations (the Pareto chart)",
        "",
        "| configuration | ms/frame | RMSE | PSNR dB | visible | under | front |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in configs:
        mark = "**yes**" if c["front"] else ""
        name = describe(c) + (" (default)" if is_default(c, doc["defaults"]) else "")
        lines.append(f"| {name} | {c['ms']:.1f} | {c['rmse']:.2e} | {c['psnr_db']:.1f} | "
                     f"{pct(c['visible_share'])} | {pct(c['under_count_share'])} | {mark} |")
    lines += ["", "## The default from the front", ""]
    for label, c in ((f"PSNR >= {MIN_PSNR_DB:g} dB", fastest_on_front(configs)),
                     (f"PSNR >= {MIN_PSNR_DB:g} dB and at most {pct(MAX_VISIBLE_SHARE)} of pixels "
                      "visibly different", fastest_on_front(configs, MAX_VISIBLE_SHARE))):
        lines.append(f"- fastest on the front with {label}: " + (
            f"**{describe(c)}**, {c['ms']:.1f} ms/frame, PSNR {c['psnr_db']:.1f} dB, "
            f"{pct(c['visible_share'])} visibly different" if c else "none") +
            (" (the chosen default, marked on the chart)." if c is not None and c is chosen else "."))
    for c in configs:
        if is_default(c, doc["defaults"]):
            better = dominating(c, configs)
            standing = ("on the front" if not better else
                        f"not on the front: {len(better)} configuration(s) at least as fast and "
                        f"as accurate, the fastest {describe(better[0])} "
                        f"({better[0]['ms']:.1f} ms/frame, {better[0]['psnr_db']:.1f} dB)")
            lines.append(f"- current default, {c['method']}-pass (the `*`): {c['ms']:.1f} "
                         f"ms/frame, PSNR {c['psnr_db']:.1f} dB, visible "
                         f"{pct(c['visible_share'])}, under-counted "
                         f"{pct(c['under_count_share'])}; {standing}.")
    lines += ["", "## KD-tree size (Figure 5, single-pass)", "",
              "| leaf cells | KD nodes | KD bytes | load ms | render ms/frame | PSNR dB |",
              "|---|---|---|---|---|---|"]
    for r in kd:
        lines.append(f"| {r['leaf']} | {r['kd_nodes']} | {r['kd_bytes']} | {r['load_ms']:.1f} | "
                     f"{r['render_ms']:.1f} | {r['psnr_db']:.1f} |")
    lines += ["", "## Image size (view 0)", "", "| method | pixels | ms/frame | ns/pixel |",
              "|---|---|---|---|"]
    for (m, px), r in sorted(image_rows.items()):
        lines.append(f"| {m} | {px} | {r['render_ms']:.1f} | {1e6 * r['render_ms'] / px:.0f} |")
    lines += ["", "## Dataset size (view 0)", "", "| method | case | tetrahedra | ms/frame |",
              "|---|---|---|---|"]
    for (m, t), r in sorted(data_rows.items()):
        lines.append(f"| {m} | {r['case']} | {t} | {r['render_ms']:.1f} |")
    u = doc["reentry_u"]  # the driver stops rather than write results without it
    lines += ["", "## Single-pass cell location behind a re-entrant boundary", "",
              "| where | covered pixels | under-counted | share | PSNR dB |", "|---|---|---|---|---|",
              f"| the test suite's re-entrant U (32x32, against exact multi-pass; off by > 2e-4) | "
              f"{u['covered']} | {u['under']} | {pct(u['under'] / max(1, u['covered']))} | "
              f"{u['psnr_db']:.1f} |"]
    for c in configs:
        if is_default(c, doc["defaults"]):
            lines.append(f"| the {doc['case']} turbine, {c['method']}-pass at the defaults (against "
                         f"the reference; alpha short by > 0.02) | | | "
                         f"{pct(c['under_count_share'])} | {c['psnr_db']:.1f} |")
    bad = sum(c["bound_hits"] for c in configs), sum(c["nan_pixels"] for c in configs)
    lines += ["", f"Walk-bound hits over all points: {bad[0]}; NaN pixels: {bad[1]}.", ""]
    return "\n".join(lines)


# The sharp transfer function (<case>_tf_sharp.json): point samples against pre-integration.

def sharp_configurations(doc):
    """The sharp sweep's configurations: as configurations(), with the sweep's own name."""
    rows = [dict(r, sweep="default") for r in doc["results"] if r["sweep"] == "tf_sharp"]
    return configurations(dict(doc, results=rows))


def config_key(c):
    s = c["settings"]
    return (c["method"], s["fine"], s["coarse"], s["preintegration"],
            s["table"], tol_of(s), s["leaf"] if c["method"] == "single" else 0,
            c.get("amr_storage"))


def passes(c, max_visible):
    return c["psnr_db"] >= MIN_PSNR_DB and c["visible_share"] <= max_visible


def visible_bar(configs):
    """MAX_VISIBLE_SHARE where some configuration of this transfer function reaches it at
    MIN_PSNR_DB; else no visible bar (1.0): the error floor of the sampling is above it."""
    return MAX_VISIBLE_SHARE if any(passes(c, MAX_VISIBLE_SHARE) for c in configs) else 1.0


def mean_ms(row):
    return sum(c["ms"] for c in row) / len(row)


def fastest_within_tie(good):
    """Of the passing rows (fastest first), those within TIME_TIE of the fastest; of them the
    one whose worst PSNR over its sets is highest. None when nothing passes."""
    if not good:
        return None
    tied = [row for row in good if mean_ms(row) <= (1.0 + TIME_TIE) * mean_ms(good[0])]
    return max(tied, key=lambda row: (min(c["psnr_db"] for c in row), -mean_ms(row)))


def both_rule(smooth_configs, sharp_configs):
    """The configurations measured on both transfer functions, each with its two results, and
    the pick: the fastest (mean of its two times, within TIME_TIE the most accurate) at
    MIN_PSNR_DB on both and at most MAX_VISIBLE_SHARE visible on each transfer function where
    any configuration gets there. Returns (pairs, pick or None, (smooth bar, sharp bar))."""
    smooth = {config_key(c): c for c in smooth_configs}
    pairs = [(smooth[config_key(c)], c) for c in sharp_configs if config_key(c) in smooth]
    pairs.sort(key=mean_ms)
    bars = (visible_bar(smooth_configs), visible_bar(sharp_configs))
    good = [p for p in pairs if passes(p[0], bars[0]) and passes(p[1], bars[1])]
    return pairs, fastest_within_tie(good), bars


def rule_over(sets):
    """The rule of both_rule over several result sets [(label, configs)] (each case's smooth and
    sharp results): the configurations measured in every set, and the fastest (mean of its
    times; within TIME_TIE the most accurate) at MIN_PSNR_DB in every set and at most
    MAX_VISIBLE_SHARE visible in each set where some configuration gets there. Returns (rows,
    pick or None, bars), rows fastest first."""
    keyed = [{config_key(c): c for c in configs} for _label, configs in sets]
    common = set(keyed[0]).intersection(*keyed[1:])
    rows = sorted(([k[key] for k in keyed] for key in common), key=mean_ms)
    bars = [visible_bar(configs) for _label, configs in sets]
    good = [row for row in rows if all(passes(c, bar) for c, bar in zip(row, bars))]
    return rows, fastest_within_tie(good), bars


def rule_over_section(sets, defaults, sources):
    rows, pick, bars = rule_over(sets)
    lines = ["## The default over every case", "",
             "The same rule over the smooth and sharp results of this case and of each smaller "
             "case whose two results files are in this directory: " + ", ".join(
                 f"{label} ({'at most ' + pct(bar) + ' visible' if bar < 1.0 else 'no visible bar'})"
                 for (label, _c), bar in zip(sets, bars)) + ". A default must pass on all of them; mean times within "
             f"{TIME_TIE:.0%} of the fastest passing one are a tie, won by the highest worst-case "
             "PSNR. "
             + sources,
             "", "| configuration | mean ms | " + " | ".join(f"{label} dB, visible"
                                                         for label, _c in sets) + " | passes |",
             "|---|---|" + "---|" * len(sets) + "---|"]
    for row in rows:
        ok = all(passes(c, bar) for c, bar in zip(row, bars))
        mark = "**pick**" if pick is row else ("yes" if ok else "")
        name = describe(row[0]) + (" (default)" if is_default(row[0], defaults) else "")
        lines.append(f"| {name} | {mean_ms(row):.1f} | " + " | ".join(
            f"{c['psnr_db']:.1f}, {pct(c['visible_share'])}" for c in row) + f" | {mark} |")
    lines += ["", f"The pick: **{describe(pick[0])}**." if pick else "No configuration passes "
              "on every case.", ""]
    return lines


def sharp_chart(doc, configs, path):
    """PSNR and visible share against time: one line per method and sampling mode over the AMR
    rates (point samples dashed, the default table solid), the other table sizes as triangles."""
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11.0, 4.4), dpi=100)
    table = doc["defaults"]["table"]
    for method in ("single", "multi"):
        colour = METHOD_COLOURS[method]
        for pre, style, label in ((False, "o--", "point samples"), (True, "s-", f"preint {table}")):
            line = sorted((c for c in configs if c["method"] == method
                           and c["settings"]["preintegration"] == pre
                           and c["settings"]["table"] == table
                           and tol_of(c["settings"]) == tol_of(doc["defaults"])),
                          key=lambda c: c["ms"])
            if not line:
                continue
            for axis, y in ((ax, "psnr_db"), (bx, "visible_share")):
                scale = 100.0 if y == "visible_share" else 1.0
                axis.plot([c["ms"] for c in line], [scale * c[y] for c in line], style,
                          color=colour, label=f"{method}-pass, {label}", markersize=5)
                for c in line:
                    axis.annotate(f"{c['settings']['fine']:g}/{c['settings']['coarse']:g}",
                                  (c["ms"], scale * c[y]), fontsize=6, textcoords="offset points",
                                  xytext=(3, 4))
        others = [c for c in configs if c["method"] == method and (
            c["settings"]["table"] != table or tol_of(c["settings"]) != tol_of(doc["defaults"]))]
        for axis, y in ((ax, "psnr_db"), (bx, "visible_share")):
            scale = 100.0 if y == "visible_share" else 1.0
            axis.scatter([c["ms"] for c in others], [scale * c[y] for c in others], marker="^",
                         color=colour, s=30, label=f"{method}-pass, other tables (pt: point)")
            for c in others:
                label = ("pt" if not c["settings"]["preintegration"] else "t") + str(c["settings"]["table"])
                if tol_of(c["settings"]) != tol_of(doc["defaults"]):
                    label += f" e{tol_of(c['settings']):g}"
                axis.annotate(label, (c["ms"], scale * c[y]), fontsize=6,
                              textcoords="offset points", xytext=(3, -9))
    ax.axhline(MIN_PSNR_DB, color="tab:red", linestyle=":", linewidth=1)
    bx.axhline(100 * MAX_VISIBLE_SHARE, color="tab:red", linestyle=":", linewidth=1)
    for axis in (ax, bx):
        axis.set_xscale("log")
        # Plain millisecond ticks: the times span less than a decade.
        axis.xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
        axis.xaxis.set_minor_formatter(matplotlib.ticker.ScalarFormatter())
        axis.tick_params(axis="x", which="minor", labelsize=7)
        axis.set_xlabel("render time per frame (ms, median of frames, mean over views)")
        axis.grid(True, which="both", alpha=0.3)
    ax.set_ylabel("PSNR vs reference (dB, linear RGBA)")
    bx.set_ylabel("pixels visibly different (%)")
    bx.set_yscale("log")
    ax.legend(fontsize=7, loc="lower right")
    fig.suptitle(f"Sharp transfer function (two opacity spikes): {doc['case']} case, "
                 f"{doc['device']}; labels: AMR fine/coarse samples per voxel", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def write_sharp(doc, docs, smooth_doc=None):
    """<case>_tf_sharp.png and .md. The rule over both transfer functions takes the smooth side
    from `smooth_doc`, else from <docs>/<case>.json when that exists (and says so)."""
    import json

    case = doc["case"]
    configs = sharp_configurations(doc)
    sharp_chart(doc, configs, docs / f"{case}_tf_sharp.png")
    if smooth_doc is None and (docs / f"{case}.json").exists():
        smooth_doc = json.loads((docs / f"{case}.json").read_text())
    spikes = ", ".join(f"[{x:g}, {a:g}]" for x, a in doc["opacity"])
    d = doc["datasets"][case]
    lines = [
        f"# Sharp transfer function: the {case} case ({doc['device']})",
        "",
        f"Made by `{doc['command']}` on {doc['date']} ({doc['machine']}); {doc['wall_s']:.0f} s "
        f"in all. Field `{doc['field']}`; {d['tets']} tetrahedra, {d['amr_patches']} AMR patches "
        f"on {d['amr_levels']} levels. Opacity points (normalized range): {spikes}. Errors are "
        "against the reference method with the same transfer function at the same view and size; "
        "`visible` and `under` as in the smooth tables (here `under` is mostly spikes "
        "under-sampled, not cells missed).",
        "",
    ]
    check = [r for r in doc["results"] if r["sweep"] == "reference_check" and "rmse" in r]
    refs = [r for r in doc["results"] if r["sweep"] == "reference"]
    if refs and check:
        c = check[0]
        lines += [f"The reference takes steps of {refs[0]['reference_step']:.4g} world units, "
                  f"{doc['reference_refine']} times smaller than its automatic step, and a "
                  f"{doc['reference_table']}-entry table (the scene's 1024-entry transfer function "
                  "without resampling; the smaller swept tables resample it). Its own "
                  f"error, from view 0 rendered again at half that step: PSNR "
                  f"{c['psnr_db']:.1f} dB, {pct(c['visible_share'])} of pixels visibly "
                  f"different; errors near that level are the reference's.", ""]
    lines += [
        "## Configurations",
        "",
        "| configuration | ms/frame | RMSE | PSNR dB | visible | under |",
        "|---|---|---|---|---|---|",
    ]
    for c in configs:
        name = describe(c) + (" (default)" if is_default(c, doc["defaults"]) else "")
        lines.append(f"| {name} | {c['ms']:.1f} | {c['rmse']:.2e} | {c['psnr_db']:.1f} | "
                     f"{pct(c['visible_share'])} | {pct(c['under_count_share'])} |")
    table = doc["defaults"]["table"]
    lines += ["", f"## Point samples against pre-integration ({table} entries)", "",
              "| method | AMR | point ms | point dB | point visible | preint ms | preint dB | "
              "preint visible | preint gain dB |", "|---|---|---|---|---|---|---|---|---|"]
    for method in ("single", "multi"):
        by_rate = {}
        for c in configs:
            s = c["settings"]
            if c["method"] == method and s["table"] == table and \
                    tol_of(s) == tol_of(doc["defaults"]):
                by_rate.setdefault((s["fine"], s["coarse"]), {})[s["preintegration"]] = c
        for (fine, coarse), pair in sorted(by_rate.items()):
            if len(pair) != 2:
                continue
            p, q = pair[False], pair[True]
            lines.append(f"| {method} | {fine:g}/{coarse:g} | {p['ms']:.1f} | {p['psnr_db']:.1f} | "
                         f"{pct(p['visible_share'])} | {q['ms']:.1f} | {q['psnr_db']:.1f} | "
                         f"{pct(q['visible_share'])} | {q['psnr_db'] - p['psnr_db']:+.1f} |")
    lines += ["", "## The default on both transfer functions of this case", ""]
    if smooth_doc is None:
        lines.append(f"No smooth results (`{case}.json`) to join: run without `--tf sharp`.")
    else:
        pairs, pick, bar = both_rule(configurations(smooth_doc), configs)
        smooth_bar, sharp_bar = bar
        def bar_text(bar):
            return (f"at most {pct(bar)} visible" if bar < 1.0 else
                    f"no visible bar (no configuration reaches {pct(MAX_VISIBLE_SHARE)})")

        lines += [f"Smooth results from `{smooth_doc['command']}` ({smooth_doc['date']}). The "
                  f"rule: the fastest configuration (mean of its two times) at {MIN_PSNR_DB:g} dB "
                  f"or better on both transfer functions, with at most {pct(MAX_VISIBLE_SHARE)} "
                  "of pixels visibly different on each transfer function where some "
                  f"configuration gets there; times within {TIME_TIE:.0%} of the fastest such "
                  "are a tie, won by the highest worst-case PSNR. Here: smooth "
                  f"{bar_text(bar[0])}, sharp "
                  f"{bar_text(bar[1])}.", "",
                  "| configuration | smooth ms | smooth dB | smooth visible | sharp ms | sharp dB "
                  "| sharp visible | passes |", "|---|---|---|---|---|---|---|---|"]
        for sm, sh in pairs:
            ok = passes(sm, smooth_bar) and passes(sh, sharp_bar)
            mark = "**pick**" if pick is not None and sh is pick[1] else ("yes" if ok else "")
            name = describe(sh) + (" (default)" if is_default(sh, doc["defaults"]) else "")
            lines.append(f"| {name} | {sm['ms']:.1f} | {sm['psnr_db']:.1f} | "
                         f"{pct(sm['visible_share'])} | {sh['ms']:.1f} | {sh['psnr_db']:.1f} | "
                         f"{pct(sh['visible_share'])} | {mark} |")
        lines.append("")
        if pick is None:
            lines.append("No configuration passes the rule on both.")
        else:
            lines.append(f"The pick: **{describe(pick[1])}**: smooth "
                         f"{pick[0]['psnr_db']:.1f} dB, {pct(pick[0]['visible_share'])} visible; "
                         f"sharp {pick[1]['psnr_db']:.1f} dB, {pct(pick[1]['visible_share'])} "
                         "visible.")
    if smooth_doc is not None:
        # The smaller cases (made before this one by --all) join this one's rule.
        sets, sources = [], []
        for other in CASE_ORDER[: CASE_ORDER.index(case)]:
            smooth_path, sharp_path = docs / f"{other}.json", docs / f"{other}_tf_sharp.json"
            if smooth_path.exists() and sharp_path.exists():
                other_smooth = json.loads(smooth_path.read_text())
                other_sharp = json.loads(sharp_path.read_text())
                sets += [(f"{other} smooth", configurations(other_smooth)),
                         (f"{other} sharp", sharp_configurations(other_sharp))]
                sources += [f"{other}: `{d['command']}` ({d['date']})"
                            for d in (other_smooth, other_sharp)]
        if sets:
            sets += [(f"{case} smooth", configurations(smooth_doc)), (f"{case} sharp", configs)]
            lines += [""] + rule_over_section(sets, doc["defaults"],
                                              "Smaller cases from " + "; ".join(sources) + ".")
    bad = sum(c["bound_hits"] for c in configs), sum(c["nan_pixels"] for c in configs)
    lines += ["", f"Walk-bound hits over all points: {bad[0]}; NaN pixels: {bad[1]}.", ""]
    (docs / f"{case}_tf_sharp.md").write_text("\n".join(lines))


# The GPU's results: bench_gpu_table3 --sweep's JSON (scripts/gpu-check's table3-<case>.json).

def gpu_doc(table3, command):
    """bench_gpu_table3's JSON as a results document: each AMR storage run (issue 9's AMR storage
    sweep) and each sweep row becomes one point at view 0, errors against the CPU reference."""
    results = []

    def point(row, sweep, settings):
        storage = row["amr_storage"]
        if row["method"] == "multi" and row.get("multi_pass_launch", "per-pass") != "per-pass":
            storage += ", " + row["multi_pass_launch"]
        results.append({
            "sweep": sweep, "case": table3["case"], "method": row["method"], "view": 0,
            "size": row["image"], "settings": settings, "amr_storage": storage,
            "render_ms": row["frame_ms_median"], "kernel_ms": row.get("kernel_ms_median", 0.0),
            "rmse": row["rmse"], "psnr_db": row["psnr_vs_reference"],
            "visible_share": row["visible_share"], "under_count_share": 0.0,
            "bound_hits": 0, "nan_pixels": 0})

    defaults = {}  # the scene's settings: the sweep's "default" row, and every storage run's
    for row in table3["sweep"]:
        settings = {"fine": row["fine"], "coarse": row["coarse"],
                    "preintegration": row["preintegration"], "table": row["table"], "leaf": 16}
        if row["sweep"] == "default":
            defaults = settings
        point(row, row["sweep"], settings)
    for row in table3.get("runs", []):
        if row["method"] != "reference" and "rmse" in row:
            point(row, "amr_storage", dict(defaults))
    return {"case": table3["case"], "device": f"GPU {table3.get('gpu', '?')}",
            "command": command, "defaults": defaults, "results": results, "table3": table3}


def write_gpu(table3, docs, command):
    """<case>_cuda.md and <case>_cuda_pareto.png from one bench_gpu_table3 --sweep JSON."""
    doc = gpu_doc(table3, command)
    case = doc["case"]
    configs = configurations(doc)
    chosen = choose_default(configs)
    pareto_chart(doc, configs, chosen, docs / f"{case}_cuda_pareto.png")
    t3 = doc["table3"]
    lines = [
        f"# Speed against accuracy on the GPU: the {case} case",
        "",
        f"Made by `{command}` ({doc['device']}; {t3.get('tets', '?')} tetrahedra, "
        f"{t3.get('amr_patches', '?')} AMR patches). Each point is timed at its image size "
        "(median of the frames) and measured at the check size against the CPU reference "
        "integrator: RMSE and PSNR over linear RGBA, `visible` as in the CPU tables.",
        "",
        "## Configurations (the Pareto chart)",
        "",
        "| configuration | ms/frame | RMSE | PSNR dB | visible | front |",
        "|---|---|---|---|---|---|",
    ]
    for c in configs:
        name = describe(c) + (" (default)" if c["settings"] == doc["defaults"]
                              and c["amr_storage"] == "texture" else "")
        lines.append(f"| {name} | {c['ms']:.2f} | {c['rmse']:.2e} | {c['psnr_db']:.1f} | "
                     f"{pct(c['visible_share'])} | {'**yes**' if c['front'] else ''} |")
    if chosen:
        lines += ["", f"Fastest on the front at {MIN_PSNR_DB:g} dB (and at most "
                  f"{pct(MAX_VISIBLE_SHARE)} visible where one gets there): **{describe(chosen)}**, "
                  f"{chosen['ms']:.2f} ms/frame, {chosen['psnr_db']:.1f} dB."]
    lines += ["", "## AMR storage (host to GPU, and the frame)", "",
              "| method | AMR storage | launch | upload ms | AMR upload ms | pack ms | device MB | "
              "frame ms | kernel ms | PSNR dB |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in t3.get("runs", []):
        lines.append(f"| {r['method']} | {r['amr_storage']} | {r.get('multi_pass_launch', '')} | "
                     f"{r['upload_ms']:.1f} | {r['amr_upload_ms']:.1f} | {r['pack_ms']:.1f} | "
                     f"{r['device_bytes'] / 1e6:.1f} | {r['frame_ms_median']:.2f} | "
                     f"{r['kernel_ms_median']:.2f} | {r.get('psnr_vs_reference', float('nan')):.1f} |")
    lines.append("")
    (docs / f"{case}_cuda.md").write_text("\n".join(lines))
