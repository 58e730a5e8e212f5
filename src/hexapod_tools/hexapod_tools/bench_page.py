"""docs/BENCHMARKS.md from the benchmarks' recorded JSON: ``python -m hexapod_tools.bench_page``.

``scripts/bench.sh --save NAME...`` writes each benchmark's JSON line, wrapped with its
provenance, to ``docs/bench/NAME.json`` (:func:`record`, through ``--record NAME``). This
module renders the page from those files and a hand-written spec,
``docs/bench/targets.yaml``::

    header: |            # Markdown before the tables (prose, no figures)
      ...
    footer: |            # Markdown after them
      ...
    benchmarks:
      - name: plant                      # docs/bench/plant.json
        title: plant model                # section heading
        description: one line on what is measured
        figures:
          - label: real-time factor
            key: rtf_plant                # dotted path into the benchmark's JSON line
            unit: ''                      # optional, after the value
            format: '.1f'                 # optional format spec (default: 4 significant digits)
            baseline: rtf_ivp             # optional dotted path: the same-run baseline
            baseline_label: solve_ivp     # optional, what the baseline is
            target: {op: '>=', value: 200}   # optional; key: another path to compare

``op`` is one of ``<=``, ``<``, ``>=``, ``>``, ``==`` or ``between`` (``value: [lo, hi]``,
inclusive). Whether a target is met is computed here from the recorded figure. A
benchmark without its file shows as *not run*; a key missing from a recorded file shows
as missing in its row, is listed on stderr, and is not counted as met.

``--check`` renders and compares with the page instead of writing it: exit status 1 when
they differ (the test ``test_bench_page`` runs it on the repository's files).
"""
from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import pathlib
import sys
from collections.abc import Sequence
from typing import Any

__all__ = ['OPS', 'SpecError', 'Rendered', 'lookup', 'target_met', 'record', 'load_spec',
           'load_records', 'render', 'main']

#: comparison name -> test of (figure, target value)
OPS = {
    '<=': lambda x, v: x <= v,
    '<': lambda x, v: x < v,
    '>=': lambda x, v: x >= v,
    '>': lambda x, v: x > v,
    '==': lambda x, v: x == v,
    'between': lambda x, v: v[0] <= x <= v[1],
}
_MISSING = object()


class SpecError(ValueError):
    """targets.yaml or a recorded file is not as :mod:`hexapod_tools.bench_page` documents."""


class Rendered:
    """What :func:`render` produces.

    Attributes
    ----------
    text : str
        The Markdown page.
    missing : list of str
        One line per key of the spec absent from a recorded file.
    not_run : list of str
        The spec's benchmarks without a recorded file.
    """

    def __init__(self, text: str, missing: list[str], not_run: list[str]) -> None:
        self.text = text
        self.missing = missing
        self.not_run = not_run


def lookup(data: Any, path: str) -> Any:
    """The value at a dotted path (``a.b.c``) of nested dicts, or the ``_MISSING`` marker.

    Parameters
    ----------
    data : dict
        A benchmark's JSON line, parsed.
    path : str
        Keys joined by dots; a key that itself holds a dot cannot be reached.

    Returns
    -------
    object
        The value; ``bench_page._MISSING`` when a key on the way is absent.
    """
    for part in path.split('.'):
        if not isinstance(data, dict) or part not in data:
            return _MISSING
        data = data[part]
    return data


def target_met(value: Any, op: str, target: Any) -> bool | None:
    """Whether ``value op target`` holds; None when the value is absent or not comparable.

    Parameters
    ----------
    value : object
        The recorded figure (a number or a bool; None when the benchmark had none).
    op : str
        One of :data:`OPS`.
    target : object
        The target value (``[lo, hi]`` for ``between``).

    Returns
    -------
    bool or None
    """
    if value is _MISSING or value is None:
        return None
    if isinstance(value, float) and not math.isfinite(value):
        return False
    try:
        return bool(OPS[op](value, target))
    except TypeError:
        return None


def record(line: str, name: str, bench_dir: pathlib.Path, *, commit: str, started_utc: str,
           loadavg_start: float, command: str) -> pathlib.Path:
    """Write one benchmark's output, wrapped with its provenance, to ``bench_dir/name.json``.

    Parameters
    ----------
    line : str
        What the benchmark printed; its last line that parses as a JSON object is taken.
    name : str
        The benchmark (``scripts/bench.sh`` name).
    bench_dir : pathlib.Path
        Where the files are (``docs/bench``).
    commit : str
        ``git rev-parse --short HEAD``, ``-dirty`` appended when the tree had changes.
    started_utc : str
        When the benchmark started (ISO 8601, UTC).
    loadavg_start : float
        The 1-minute load average when it started; the one at its end is read here.
    command : str
        The command that ran it.

    Returns
    -------
    pathlib.Path
        The file written (replaced when it existed: the latest run of the benchmark).
    """
    result = None
    for text in reversed(line.strip().splitlines()):
        try:
            result = json.loads(text)
        except json.JSONDecodeError:
            continue
        if isinstance(result, dict):
            break
        result = None
    if result is None:
        raise SpecError(f'{name}: no JSON object in the benchmark output: {line.strip()[-300:]!r}')
    t0 = datetime.datetime.fromisoformat(started_utc.replace('Z', '+00:00'))
    now = datetime.datetime.now(datetime.timezone.utc)
    doc = {
        'benchmark': name,
        'commit': commit,
        'recorded_utc': started_utc,
        'duration_s': round((now - t0).total_seconds(), 1),
        'machine_cpus': os.cpu_count(),
        'loadavg_1min_start': round(float(loadavg_start), 2),
        'loadavg_1min_end': round(os.getloadavg()[0], 2),
        'command': command,
        'result': result,
    }
    bench_dir.mkdir(parents=True, exist_ok=True)
    path = bench_dir / f'{name}.json'
    tmp = path.with_suffix('.json.tmp')
    tmp.write_text(json.dumps(doc, indent=2) + '\n')
    tmp.replace(path)    # a reader never sees half a file
    return path


def load_spec(path: pathlib.Path) -> dict:
    """Read and check targets.yaml (the layout in the module docstring).

    Raises
    ------
    SpecError
        A benchmark without name or figures, a figure without key, an unknown ``op``.
    """
    import yaml

    spec = yaml.safe_load(path.read_text())
    if not isinstance(spec, dict) or not isinstance(spec.get('benchmarks'), list):
        raise SpecError(f'{path}: needs a "benchmarks" list')
    for b in spec['benchmarks']:
        if not isinstance(b, dict) or not b.get('name') or not isinstance(b.get('figures'), list):
            raise SpecError(f'{path}: each benchmark needs a name and a figures list: {b!r}')
        for f in b['figures']:
            if not isinstance(f, dict) or not f.get('key'):
                raise SpecError(f'{path}: {b["name"]}: each figure needs a key: {f!r}')
            t = f.get('target')
            if t is not None:
                if not isinstance(t, dict) or t.get('op') not in OPS or 'value' not in t:
                    raise SpecError(f'{path}: {b["name"]}.{f["key"]}: target needs op (one of '
                                    f'{", ".join(OPS)}) and value: {t!r}')
                if t['op'] == 'between' and not (isinstance(t['value'], list) and len(t['value']) == 2):
                    raise SpecError(f'{path}: {b["name"]}.{f["key"]}: between needs value: [lo, hi]')
    return spec


def load_records(bench_dir: pathlib.Path, names: Sequence[str]) -> dict[str, dict]:
    """The recorded files of the named benchmarks that exist (name -> the file's object)."""
    out = {}
    for name in names:
        path = bench_dir / f'{name}.json'
        if not path.exists():
            continue
        doc = json.loads(path.read_text())
        if not isinstance(doc, dict) or not isinstance(doc.get('result'), dict):
            raise SpecError(f'{path}: not a recorded benchmark (no "result" object)')
        out[name] = doc
    return out


def _fmt(value: Any, spec: str | None = None, unit: str = '') -> str:
    """A figure as page text: bools yes/no, numbers by ``spec`` (default 4 significant
    digits), lists and dicts item by item."""
    if value is None:
        text = 'none'
    elif isinstance(value, bool):
        text = 'yes' if value else 'no'
    elif isinstance(value, (int, float)):
        text = format(value, spec) if spec else (str(value) if isinstance(value, int) else f'{value:.4g}')
    elif isinstance(value, list):
        return ', '.join(_fmt(v, spec, unit) for v in value)
    elif isinstance(value, dict):
        return ', '.join(f'{k} {_fmt(v, spec, unit)}' for k, v in value.items())
    else:
        text = str(value)
    return f'{text} {unit}'.rstrip() if unit and not isinstance(value, bool) else text


def _cell(text: str) -> str:
    return text.replace('|', '\\|').replace('\n', ' ')


def _target_text(t: dict, unit: str, own_key: bool) -> str:
    v = t['value']
    text = (f'{_fmt(v[0])} to {_fmt(v[1])}' if t['op'] == 'between' else f'{t["op"]} {_fmt(v)}')
    text = f'{text} {unit}'.rstrip() if unit else text
    return text if own_key else f'`{t["key"]}` {text}'


def _provenance(doc: dict) -> str:
    return (f'Recorded at commit `{doc.get("commit", "?")}`, {doc.get("recorded_utc", "?")} '
            f'({doc.get("duration_s", "?")} s), {doc.get("machine_cpus", "?")} CPUs, load average '
            f'(1 min) {doc.get("loadavg_1min_start", "?")} at the start, '
            f'{doc.get("loadavg_1min_end", "?")} at the end: `{doc.get("command", "?")}`.')


def render(spec: dict, records: dict[str, dict], *, bench_dir_label: str = 'docs/bench') -> Rendered:
    """The page from the spec and the recorded files.

    Parameters
    ----------
    spec : dict
        From :func:`load_spec`.
    records : dict
        From :func:`load_records`: benchmark name -> recorded file.
    bench_dir_label : str
        How the page names the directory of the files.

    Returns
    -------
    Rendered
    """
    missing: list[str] = []
    not_run: list[str] = []
    summary = ['| benchmark | recorded | targets met |', '|---|---|---|']
    sections: list[str] = []
    for b in spec['benchmarks']:
        name = b['name']
        title = b.get('title', name)
        anchor_title = f'`{name}`: {title}' if title != name else f'`{name}`'
        lines = [f'## {anchor_title}', '']
        if b.get('description'):
            lines += [b['description'].strip(), '']
        doc = records.get(name)
        if doc is None:
            not_run.append(name)
            summary.append(f'| `{name}` | not run | - |')
            lines += [f'*Not run*: no `{bench_dir_label}/{name}.json` yet '
                      f'(`scripts/bench.sh --save {name}`).', '']
            sections.append('\n'.join(lines))
            continue
        result = doc['result']
        lines += [_provenance(doc), '',
                  '| figure | measured | baseline in the same run | target | met |',
                  '|---|---|---|---|---|']
        n_targets = n_met = 0
        for f in b['figures']:
            unit = f.get('unit', '')
            spec_fmt = f.get('format')
            value = lookup(result, f['key'])
            label = f'{f["label"]} (`{f["key"]}`)' if f.get('label') else f'`{f["key"]}`'
            if value is _MISSING:
                missing.append(f'{name}: no key {f["key"]} in {bench_dir_label}/{name}.json')
                measured = f'**missing**: no `{f["key"]}` in {name}.json'
            else:
                measured = _fmt(value, spec_fmt, unit)
            base = '-'
            if f.get('baseline'):
                bval = lookup(result, f['baseline'])
                if bval is _MISSING:
                    missing.append(f'{name}: no key {f["baseline"]} (baseline) in {bench_dir_label}/{name}.json')
                    base = f'**missing**: no `{f["baseline"]}` in {name}.json'
                else:
                    base = _fmt(bval, spec_fmt, unit)
                    if f.get('baseline_label'):
                        base = f'{base} ({f["baseline_label"]})'
            elif f.get('baseline_label'):
                base = f['baseline_label']
            target, met = '-', '-'
            t = f.get('target')
            if t is not None:
                tkey = t.get('key', f['key'])
                tval = value if tkey == f['key'] else lookup(result, tkey)
                if tval is _MISSING and tkey != f['key']:
                    missing.append(f'{name}: no key {tkey} (target) in {bench_dir_label}/{name}.json')
                target = _target_text(t, unit, tkey == f['key'])
                ok = target_met(tval, t['op'], t['value'])
                n_targets += 1
                n_met += ok is True
                met = {True: 'yes', False: '**no**', None: '? (no figure)'}[ok]
            lines.append('| ' + ' | '.join(_cell(c) for c in (label, measured, base, target, met)) + ' |')
        lines.append('')
        summary.append(f'| [`{name}`](#{_anchor(anchor_title)}) | `{doc.get("commit", "?")}`, '
                       f'{doc.get("recorded_utc", "?")}, load {doc.get("loadavg_1min_start", "?")}'
                       f'-{doc.get("loadavg_1min_end", "?")} | '
                       f'{f"{n_met} of {n_targets}" if n_targets else "no target"} |')
        sections.append('\n'.join(lines))
    parts = ['<!-- Generated by `python -m hexapod_tools.bench_page` from docs/bench/*.json and '
             'docs/bench/targets.yaml: edit those, not this page. -->', '']
    if spec.get('header'):
        parts += [spec['header'].rstrip(), '']
    parts += ['\n'.join(summary), '']
    parts += sections
    if spec.get('footer'):
        parts += [spec['footer'].rstrip(), '']
    text = '\n'.join(parts).rstrip() + '\n'
    return Rendered(text, missing, not_run)


def _anchor(title: str) -> str:
    """GitHub's heading anchor: lower case, punctuation but '-' and '_' dropped, spaces to '-'."""
    keep = ''.join(c for c in title.lower() if c.isalnum() or c in ' -_')
    return keep.replace(' ', '-')


def _default_root() -> pathlib.Path:
    root = os.environ.get('HEXAPOD_ROOT')
    return pathlib.Path(root) if root else pathlib.Path.cwd()


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog='python -m hexapod_tools.bench_page',
                                 description='Render docs/BENCHMARKS.md from docs/bench/*.json and '
                                             'docs/bench/targets.yaml.')
    ap.add_argument('--root', type=pathlib.Path, default=None,
                    help='the repository (default $HEXAPOD_ROOT, else the current directory)')
    ap.add_argument('--bench-dir', type=pathlib.Path, default=None, help='default ROOT/docs/bench')
    ap.add_argument('--spec', type=pathlib.Path, default=None, help='default BENCH_DIR/targets.yaml')
    ap.add_argument('--out', type=pathlib.Path, default=None, help='default ROOT/docs/BENCHMARKS.md')
    ap.add_argument('--check', action='store_true',
                    help='write nothing; exit status 1 when the page differs from what the JSON renders')
    rec = ap.add_argument_group('recording (scripts/bench.sh --save)')
    rec.add_argument('--record', metavar='NAME',
                     help='read a benchmark\'s output on stdin, write BENCH_DIR/NAME.json with its provenance')
    rec.add_argument('--commit')
    rec.add_argument('--started-utc')
    rec.add_argument('--loadavg-start', type=float)
    rec.add_argument('--command')
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """Render (or check, or record); exit status 0, 1 when ``--check`` finds the page stale,
    2 on a bad spec or file."""
    ap = build_parser()
    args = ap.parse_args(argv)
    root = args.root or _default_root()
    bench_dir = args.bench_dir or root / 'docs' / 'bench'
    if args.record:
        need = [o for o in ('commit', 'started_utc', 'loadavg_start', 'command') if getattr(args, o) is None]
        if need:
            ap.error('--record needs ' + ', '.join('--' + o.replace('_', '-') for o in need))
        try:
            path = record(sys.stdin.read(), args.record, bench_dir, commit=args.commit,
                          started_utc=args.started_utc, loadavg_start=args.loadavg_start,
                          command=args.command)
        except SpecError as exc:
            print(f'bench_page: error: {exc}', file=sys.stderr)
            return 2
        print(f'bench_page: wrote {path}', file=sys.stderr)
        return 0
    spec_path = args.spec or bench_dir / 'targets.yaml'
    out = args.out or root / 'docs' / 'BENCHMARKS.md'
    try:
        spec = load_spec(spec_path)
        records = load_records(bench_dir, [b['name'] for b in spec['benchmarks']])
    except (SpecError, OSError, json.JSONDecodeError) as exc:
        print(f'bench_page: error: {exc}', file=sys.stderr)
        return 2
    page = render(spec, records)
    for m in page.missing:
        print(f'bench_page: missing: {m}', file=sys.stderr)
    if page.not_run:
        print(f'bench_page: not run: {", ".join(page.not_run)}', file=sys.stderr)
    if args.check:
        current = out.read_text() if out.exists() else ''
        if current != page.text:
            print(f'bench_page: {out} is not what {bench_dir}/*.json renders: run '
                  '`python -m hexapod_tools.bench_page`', file=sys.stderr)
            return 1
        return 0
    out.write_text(page.text)
    print(f'bench_page: wrote {out}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
