#!/usr/bin/env python3
"""A scene at another size: scene_at.py SCENE.json SIZE OUT.json.

Writes SCENE with its camera at SIZE x SIZE pixels and every shader "path"
made absolute (resolved against SCENE's folder), so that OUT can live in any
folder. The bench scripts render the stock scenes at their own sizes this way.
"""
import json
import os
import sys


def main():
    if len(sys.argv) != 4:
        sys.exit("usage: scene_at.py SCENE.json SIZE OUT.json")
    scene, size, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    with open(scene) as f:
        s = json.load(f)
    s["camera"]["width"] = s["camera"]["height"] = size
    base = os.path.dirname(os.path.abspath(scene))
    for sh in s.get("shaders", {}).values():
        if isinstance(sh, dict) and "path" in sh:
            sh["path"] = os.path.join(base, sh["path"])
    with open(out, "w") as f:
        json.dump(s, f)


if __name__ == "__main__":
    main()
