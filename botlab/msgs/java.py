"""botlab's LCM types for Java tools (lcm-spy, lcm-logplayer-gui): generated, compiled, in one jar.

`build_jar()` runs the lcm wheel's lcm-gen on lcmtypes/*.lcm with --java, compiles the sources with
javac against the wheel's lcm.jar and zips the classes into a jar. lcm-spy finds the types on its
class path (the wheel's lcm-spy script adds $CLASSPATH) and decodes every botlab channel by its
fingerprint. The default jar lives in the user's cache, named by a hash of the .lcm sources, so it
is rebuilt exactly when the types change.

`python -m botlab.msgs.java [--out JAR]` (what `make lcmtypes` runs) builds it and prints its path.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path

from botlab.errors import BotlabError
from botlab.msgs.generate import LCMTYPES, lcm_gen


def lcm_jar() -> Path:
    """The lcm.jar the lcm wheel ships (share/java beside its scripts)."""
    data = Path(sysconfig.get_path("data"))
    for candidate in (data / "share" / "java" / "lcm.jar",
                      Path(sysconfig.get_path("purelib")) / "share" / "java" / "lcm.jar"):
        if candidate.exists():
            return candidate
    raise BotlabError("lcm.jar not found: install the lcm wheel (pip install lcm), which ships it")


def java_tools() -> tuple[str, str] | None:
    """(java, javac) when a JDK is on PATH, else None."""
    java, javac = shutil.which("java"), shutil.which("javac")
    return (java, javac) if java and javac else None


def sources() -> list[Path]:
    found = sorted(LCMTYPES.glob("*/*.lcm"))
    if not found:
        raise BotlabError(f"no LCM type definitions in {LCMTYPES}: the Java types are built from a source "
                          "checkout of botlab (lcmtypes/)")
    return found


def types_hash() -> str:
    h = hashlib.sha256()
    for path in sources():
        h.update(path.relative_to(LCMTYPES).as_posix().encode() + b"\0" + path.read_bytes())
    return h.hexdigest()[:12]


def default_jar() -> Path:
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "botlab"
    return cache / f"botlab_lcmtypes-{types_hash()}.jar"


def build_jar(out: Path | None = None) -> Path:
    """Generate, compile and pack the Java types; returns the jar's path."""
    tools = java_tools()
    if tools is None:
        raise BotlabError("no JDK here (java and javac not on PATH): install one (apt-get install default-jdk) "
                          "to build the lcm-spy types, or use `botlab spy --tui`")
    out = Path(out) if out is not None else default_jar()
    with tempfile.TemporaryDirectory(prefix="botlab-java-") as tmp:
        src, classes = Path(tmp) / "src", Path(tmp) / "classes"
        _run([lcm_gen(), "--java", "--jpath", str(src), *map(str, sources())], "lcm-gen")
        java_files = sorted(str(p) for p in src.rglob("*.java"))
        _run([tools[1], "-nowarn", "-encoding", "UTF-8", "-cp", str(lcm_jar()), "-d", str(classes), *java_files],
             "javac")
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
            partial = out.with_name(out.name + ".part")
            with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as jar:
                jar.writestr("META-INF/MANIFEST.MF", "Manifest-Version: 1.0\r\nCreated-By: botlab\r\n\r\n")
                for cls in sorted(classes.rglob("*.class")):
                    jar.write(cls, cls.relative_to(classes).as_posix())
            partial.replace(out)
        except OSError as exc:
            raise BotlabError(f"cannot write {out}: {exc.strerror or exc}") from None
    return out


def ensure_jar(jar: Path | None = None) -> Path:
    """The given jar (which must exist), else the cached one for the current types, built if missing."""
    if jar is not None:
        if not Path(jar).is_file():
            raise BotlabError(f"{jar}: no such jar (build one with `botlab spy --build --jar {jar}`)")
        return Path(jar)
    path = default_jar()
    return path if path.is_file() else build_jar(path)


# Decodes every event of a log the way lcm-spy does: lcm-spy's own type database (the classes on the
# class path, by fingerprint) and each class's byte[] constructor. Prints channel, events, decoded, class.
_CHECKER = """
import java.io.*;
import java.util.*;
import lcm.logging.Log;
import lcm.spy.LCMTypeDatabase;

public class BotlabSpyCheck {
    public static void main(String[] args) throws Exception {
        LCMTypeDatabase db = new LCMTypeDatabase();
        if (args[0].equals("--types")) {
            for (int i = 1; i < args.length; i++) {
                Class<?> cls = Class.forName(args[i]);
                long fp = cls.getField("LCM_FINGERPRINT").getLong(null);
                Class<?> found = db.getClassByFingerprint(fp);
                System.out.println(args[i] + "\t" + Long.toHexString(fp) + "\t" + (found == null ? "-" : found.getName()));
            }
            return;
        }
        Log log = new Log(args[0], "r");
        Map<String, long[]> counts = new TreeMap<>();
        Map<String, String> names = new TreeMap<>();
        while (true) {
            Log.Event event;
            try {
                event = log.readNext();
            } catch (EOFException end) {
                break;
            }
            long[] c = counts.computeIfAbsent(event.channel, k -> new long[2]);
            c[0]++;
            if (event.data.length < 8) continue;
            long fp = new DataInputStream(new ByteArrayInputStream(event.data)).readLong();
            Class<?> cls = db.getClassByFingerprint(fp);
            if (cls == null) continue;
            try {
                cls.getConstructor(byte[].class).newInstance((Object) event.data);
                c[1]++;
                names.put(event.channel, cls.getName());
            } catch (Exception bad) {
            }
        }
        for (Map.Entry<String, long[]> e : counts.entrySet()) {
            System.out.println(e.getKey() + "\t" + e.getValue()[0] + "\t" + e.getValue()[1] + "\t"
                               + names.getOrDefault(e.getKey(), "-"));
        }
    }
}
"""


def _checker(args: list[str], jar: Path) -> list[list[str]]:
    """Compile and run the lcm-spy check headless (java.awt.headless); its output rows."""
    tools = java_tools()
    if tools is None:
        raise BotlabError("no JDK here (java and javac not on PATH)")
    with tempfile.TemporaryDirectory(prefix="botlab-spycheck-") as tmp:
        source = Path(tmp) / "BotlabSpyCheck.java"
        source.write_text(_CHECKER)
        classpath = os.pathsep.join([str(lcm_jar()), str(jar), tmp])
        _run([tools[1], "-nowarn", "-cp", classpath, "-d", tmp, str(source)], "javac")
        done = subprocess.run([tools[0], "-Djava.awt.headless=true", "-cp", classpath, "BotlabSpyCheck", *args],
                              capture_output=True, text=True)
    if done.returncode != 0:
        raise BotlabError(f"the lcm-spy check failed: {done.stderr.strip()[-2000:]}")
    # lcm's class discovery prints its own notes on stdout: keep only the checker's tab-separated rows
    return [line.split("\t") for line in done.stdout.splitlines() if line.count("\t") in (2, 3)]


def spy_decodes(log: str, jar: Path) -> dict[str, tuple[int, int, str]]:
    """channel -> (events, events lcm-spy's type database decodes, Java class) for a log."""
    if not Path(log).is_file():
        raise BotlabError(f"{log}: no such log file")
    return {ch: (int(n), int(ok), cls) for ch, n, ok, cls in _checker([str(Path(log).resolve())], jar)}


def spy_types(class_names: list[str], jar: Path) -> dict[str, tuple[int, str]]:
    """Java class -> (its LCM_FINGERPRINT, the class lcm-spy's database finds for it)."""
    return {name: (int(fp, 16), found) for name, fp, found in _checker(["--types", *class_names], jar)}


def _run(argv: list[str], what: str) -> None:
    done = subprocess.run(argv, capture_output=True, text=True)
    if done.returncode != 0:
        raise BotlabError(f"{what} failed (exit {done.returncode}): {(done.stderr or done.stdout).strip()[-2000:]}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m botlab.msgs.java", description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=None, help="jar to write (default: the user cache, by types hash)")
    args = parser.parse_args(argv)
    try:
        path = build_jar(Path(args.out) if args.out else None)
    except BotlabError as exc:
        print(f"botlab: error: {exc}", file=sys.stderr)
        return exc.exit_code
    print(f"built {path} ({len(sources())} LCM types)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
