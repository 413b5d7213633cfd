#!/usr/bin/env python3
"""The Blender script without Blender (ctest exporters-blender-script*).

  blender_script_check.py --template exporters/blender/shadeval_blender.py
      The source file is valid Python (ast.parse + compile) and holds the scene placeholder
      exactly once, as the one string of the SCENE line.
  blender_script_check.py --written SHADEVAL OUT_DIR SCENE.json...
      `SHADEVAL export SCENE --to blender` for each scene (plus a scene of hostile strings
      made from the first one): the written script is valid Python, and its SCENE line holds
      base64 of the scene's JSON (format shadeval-blender/1, the scene's name and
      description), nothing else changed from the template.
"""
import ast
import base64
import json
import os
import subprocess
import sys

MARKER = "@SCENE_BASE64@"


def fail(msg):
    sys.exit("blender_script_check: " + msg)


def scene_string(path, source):
    """Parses and compiles `source`; returns the string in SCENE = json.loads(
    base64.b64decode("...").decode("utf-8"))."""
    try:
        tree = ast.parse(source, path)
        compile(tree, path, "exec")
    except SyntaxError as e:
        fail("%s: not valid Python: %s" % (path, e))
    found = []
    for node in tree.body:
        if (isinstance(node, ast.Assign) and len(node.targets) == 1 and
                isinstance(node.targets[0], ast.Name) and node.targets[0].id == "SCENE"):
            found.append(node)
    if len(found) != 1:
        fail("%s: expected one top-level SCENE = ..., found %d" % (path, len(found)))
    want = ast.unparse(ast.parse('json.loads(base64.b64decode(X).decode("utf-8"))'))
    call = found[0].value
    try:
        decode = call.args[0]
        b64 = decode.func.value
        text = b64.args[0].value
        assert isinstance(text, str)
        shape = ast.unparse(call).replace(ast.unparse(b64.args[0]), "X")
    except (AttributeError, IndexError, AssertionError):
        fail("%s: SCENE is not %s" % (path, want))
    if shape != want:
        fail("%s: SCENE is %s, expected %s" % (path, shape, want))
    return text


def check_template(path):
    with open(path, encoding="utf-8") as f:
        source = f.read()
    if source.count(MARKER) != 1:
        fail("%s: the placeholder %s occurs %d times, expected once" %
             (path, MARKER, source.count(MARKER)))
    if scene_string(path, source) != MARKER:
        fail("%s: the placeholder is not the SCENE line's string" % path)
    print("%s: valid Python, one placeholder" % path)


def check_written(shadeval, out_dir, scenes):
    template_dir = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..",
                                "exporters", "blender")
    with open(os.path.join(template_dir, "shadeval_blender.py"), encoding="utf-8") as f:
        template = f.read()
    os.makedirs(out_dir, exist_ok=True)
    # Strings that would break out of a Python literal if they were spliced in as text.
    with open(scenes[0], encoding="utf-8") as f:
        hostile = json.load(f)
    hostile["name"] = "hostile"
    hostile["description"] = "\"\"\" ''' \\ \n\")\n__import__('os').system('false')\n# " + MARKER
    hostile_path = os.path.join(out_dir, "hostile.json")
    with open(hostile_path, "w", encoding="utf-8") as f:
        json.dump(hostile, f)
    for scene in list(scenes) + [hostile_path]:
        with open(scene, encoding="utf-8") as f:
            data = json.load(f)
        folder = os.path.join(out_dir, data["name"])
        run = subprocess.run([shadeval, "export", scene, "--to", "blender", "-o", folder],
                             capture_output=True, text=True)
        if run.returncode != 0:
            fail("%s: shadeval export exited %d: %s" % (scene, run.returncode, run.stderr))
        path = os.path.join(folder, data["name"] + ".py")
        with open(path, encoding="utf-8") as f:
            source = f.read()
        text = scene_string(path, source)
        if source.replace(text, MARKER, 1) != template:
            fail("%s: differs from the template beyond the SCENE string" % path)
        try:
            decoded = json.loads(base64.b64decode(text, validate=True).decode("utf-8"))
        except ValueError as e:
            fail("%s: the SCENE string is not base64 of JSON: %s" % (path, e))
        if decoded.get("format") != "shadeval-blender/1":
            fail("%s: format %r" % (path, decoded.get("format")))
        if decoded.get("name") != data["name"]:
            fail("%s: name %r, expected %r" % (path, decoded.get("name"), data["name"]))
        if decoded.get("description", "") != data.get("description", ""):
            fail("%s: the description did not survive" % path)
        print("%s: valid Python, the scene's data" % path)


def main(argv):
    if len(argv) == 2 and argv[0] == "--template":
        check_template(argv[1])
    elif len(argv) >= 4 and argv[0] == "--written":
        check_written(argv[1], argv[2], argv[3:])
    else:
        fail("usage: --template FILE.py | --written SHADEVAL OUT_DIR SCENE.json...")


if __name__ == "__main__":
    main(sys.argv[1:])
