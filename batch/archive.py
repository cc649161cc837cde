"""What a facemo batch run is asked to do: the takes of an archive, who speaks in them, what each
speaker's models learn from, and the sentences to synthesise (docs/batch.md).

An archive is a folder of session folders of take folders, as facemo-capture, facemo-fixture and
facemo-import write them (docs/formats/take-folder.md). A take is a folder with a take.json; the
speaker is its `subject`. The plan is made once per run, before Snakemake builds its graph, and is
written to OUT/plan.json so that the summary can say what happened to every take.
"""

import json
import os
import re

TAKE_FORMAT = "facemo-take"
TAKE_VERSION = 1
NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._+-]*$")


def speaker_slug(subject):
    """The folder name of a speaker: the subject with every run of other characters as '-'."""
    slug = re.sub(r"[^A-Za-z0-9._+]+", "-", subject.strip()).strip("-.")
    return slug or "unnamed"


class Take:
    def __init__(self, session, name, folder, manifest):
        self.session = session
        self.name = name
        self.folder = folder
        self.subject = manifest["subject"]
        self.speaker = speaker_slug(self.subject)
        self.expression = manifest.get("expression", "")
        self.sentence = manifest.get("sentence", "")
        files = manifest.get("files", {})
        # Every file the manifest names is an input of the take's jobs, so that a changed file
        # (a re-exported C3D, a replaced video) reprocesses the take.
        self.files = sorted(os.path.join(folder, f["path"]) for f in files.values())
        self.audio = os.path.join(folder, files["audio"]["path"]) if "audio" in files else None
        self.video = os.path.join(folder, files["video"]["path"]) if "video" in files else None
        # A range-of-motion take (held, labelled poses: docs/learn.md, "ROM calibration") is not
        # speech: it calibrates its speaker instead of teaching the models.
        self.rom = self.expression == "rom" or "poses" in files

    @property
    def key(self):
        return self.session + "/" + self.name

    @property
    def inputs(self):
        return [os.path.join(self.folder, "take.json")] + self.files


def _read_manifest(path):
    with open(path, "rb") as f:
        data = f.read(16 << 20)
        if f.read(1):
            raise ValueError("larger than 16 MiB (a take.json holds a few kB)")
    m = json.loads(data.decode("utf-8"))
    if not isinstance(m, dict):
        raise ValueError("expected a JSON object")
    if m.get("format") != TAKE_FORMAT:
        raise ValueError("field format: expected \"%s\", found %r" % (TAKE_FORMAT, m.get("format")))
    if not isinstance(m.get("version"), int) or m["version"] > TAKE_VERSION:
        raise ValueError("field version: expected an integer up to %d, found %r"
                         % (TAKE_VERSION, m.get("version")))
    if not isinstance(m.get("subject"), str) or not m["subject"].strip():
        raise ValueError("field subject: expected the speaker's name (a non-empty string)")
    files = m.get("files", {})
    if not isinstance(files, dict):
        raise ValueError("field files: expected an object of role -> {path, bytes, sha256}")
    for role, entry in files.items():
        p = entry.get("path") if isinstance(entry, dict) else None
        if not isinstance(p, str) or not p or os.path.isabs(p) or ".." in p.split("/"):
            raise ValueError("field files.%s.path: expected a name inside the take folder" % role)
    if "markers" not in files:
        raise ValueError("field files.markers: expected the take's C3D")
    return m


def scan(archive, exclude=(), references=None):
    """The plan of a batch run over ARCHIVE.

    Returns a dict: takes (key -> Take), speakers (slug -> {subject, reference, takes}), and
    problems (key -> reason) for takes that cannot enter the workflow at all (unreadable
    take.json, unfinished capture, no neutral take to normalize onto), excluded (keys).
    """
    references = dict(references or {})
    takes, problems, subjects = {}, {}, {}
    excluded = sorted(set(exclude))
    if not os.path.isdir(archive):
        raise SystemExit("facemo-batch: error: archive %s: expected a folder of session folders"
                         % archive)
    for session in sorted(os.listdir(archive)):
        sdir = os.path.join(archive, session)
        if not os.path.isdir(sdir) or session.startswith("."):
            continue
        for name in sorted(os.listdir(sdir)):
            folder = os.path.join(sdir, name)
            if not os.path.isdir(folder) or name.startswith(".") or name == "truth":
                continue
            key = session + "/" + name
            if key in excluded:
                continue
            if name.endswith(".partial"):
                problems[key] = ("an unfinished capture: recover it (facemo-capture --recover %s)"
                                 % folder)
                continue
            manifest = os.path.join(folder, "take.json")
            if not os.path.exists(manifest):
                continue  # not a take (a folder of notes, the session's videos ...)
            if not NAME.match(session) or not NAME.match(name):
                problems[key] = "folder name: expected letters, digits and . _ + - only"
                continue
            try:
                take = Take(session, name, folder, _read_manifest(manifest))
            except (OSError, ValueError, KeyError, TypeError) as e:
                problems[key] = "%s: %s" % (manifest, e)
                continue
            other = subjects.setdefault(take.speaker, take.subject)
            if other != take.subject:
                problems[key] = ("subject %r has the folder name %s, as %r has: rename one"
                                 % (take.subject, take.speaker, other))
                continue
            takes[key] = take
    speakers = {}
    for key, take in takes.items():
        s = speakers.setdefault(take.speaker, {"subject": take.subject, "takes": [], "rom": None})
        if not take.rom:
            s["takes"].append(key)
        elif s["rom"] is None:
            s["rom"] = key  # the first ROM take (sorted) calibrates; --exclude picks another
        else:
            problems[key] = ("a second ROM take of %s (%s calibrates): --exclude one"
                             % (take.subject, s["rom"]))
    for key in [k for k in takes if k in problems]:
        del takes[key]
    for slug, s in sorted(speakers.items()):
        ref = references.get(slug)
        if ref is None:
            neutral = [k for k in s["takes"] if takes[k].expression == "neutral"]
            ref = neutral[0] if neutral else None
        if ref not in s["takes"]:
            why = ("reference %s: not a take of %s" % (ref, s["subject"]) if ref else
                   "%s has no neutral take to normalize the head onto (docs/normalize.md); "
                   "name one with --reference %s=SESSION/TAKE" % (s["subject"], slug))
            for k in s["takes"] + ([s["rom"]] if s["rom"] else []):
                problems[k] = why
                del takes[k]
            del speakers[slug]
            continue
        s["reference"] = ref
    return {"takes": takes, "speakers": speakers, "problems": problems, "excluded": excluded}


def read_synth_list(path, speakers):
    """Lines `NAME SPEAKER EXPRESSION TEXT...` (tab- or space-separated; # comments). EXPRESSION is
    neutral or one the speaker's expression space knows; TEXT is synthesised from the speaker's
    learned phone durations. Returns a list of dicts."""
    items, names = [], set()
    if not path:
        return items
    with open(path, encoding="utf-8") as f:
        for n, line in enumerate(f, 1):
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            parts = line.split(None, 3)
            where = "%s:%d" % (path, n)
            if len(parts) < 4:
                raise SystemExit("facemo-batch: error: %s: expected NAME SPEAKER EXPRESSION TEXT"
                                 % where)
            name, speaker, expression, text = parts
            if not NAME.match(name) or name in names:
                raise SystemExit("facemo-batch: error: %s: NAME %r: expected a unique folder name"
                                 % (where, name))
            if speaker not in speakers:
                raise SystemExit("facemo-batch: error: %s: SPEAKER %r: expected one of %s"
                                 % (where, speaker, ", ".join(sorted(speakers)) or "(none)"))
            names.add(name)
            items.append({"name": name, "speaker": speaker, "expression": expression,
                          "text": text})
    return items


def plan_json(plan, synth):
    return {
        "format": "facemo-batch-plan",
        "version": 1,
        "takes": {k: {"speaker": t.speaker, "expression": t.expression,
                      "sync": bool(t.video and t.audio) and not t.rom, "rom": t.rom}
                  for k, t in sorted(plan["takes"].items())},
        "speakers": {k: {"subject": s["subject"], "reference": s["reference"],
                         "takes": sorted(s["takes"]), "rom": s["rom"]}
                     for k, s in sorted(plan["speakers"].items())},
        "retarget_face": plan.get("retarget_face", ""),
        "problems": dict(sorted(plan["problems"].items())),
        "excluded": plan["excluded"],
        "synth": synth,
    }
