#!/usr/bin/python3
"""Error against run time, parzsweep and VTK side by side in one run.

For each scene and image size: the converged reference (bench_kernel --reference-out, the
trilinear field sampled every 1/16 cell in double), then, all on one pinned core, one after
the other:
  parzsweep  every render.traversal x render.segment_samples x render.early_termination, and
             render.termination_fill at one sample, both traversals, early_termination 1e-2..2e-1
  VTK        vtkFixedPointVolumeRayCastMapper at sample distances 1, 0.5, 0.25, 0.125
             (../shared/peers/vtk_render.py, the scene's own model)
  VTK exact  on fuel at 512: vtkUnstructuredGridVolumeZSweepMapper, vtkProjectedTetrahedraMapper
             and vtkUnstructuredGridVolumeRayCastMapper on the grid cut into tetrahedra
             (bench/vtk_exact.py), the active cells only and every cell
Each row: median frame time on one thread (parzsweep's includes the per-frame set-up), RMSE
and max abs error of the colour against the reference: float for parzsweep, and 8-bit for
every renderer (VTK only gives 8-bit images; parzsweep's image is quantised as its PNG
writer does, so the 8-bit columns compare like with like).

  bench/error_time.py [--scenes fuel lobster cthead mri_head] [--sizes 512 1024] [--frames 3]
                      [--goal-rounds 3] [--work build/error_time] [--no-vtk] [--doc docs/results.md]

Then, per VTK point, the goal pair is timed again in --goal-rounds alternating rounds (VTK, then the
fastest lower-error parzsweep setting of each traversal), and the document's goal lines give the
median of the rounds' ratios.

JSON lines go to stdout and WORK/rows.jsonl; an interrupted run resumes from that file. With
--doc, the section between the error_time markers in that file is regenerated: per scene a
table and two SVG charts (docs/error_time/), error against time, log-log. Needs the
release-bench build, and for VTK the peer's packages (../shared/peers/README.md) and xvfb.
"""
import argparse
import collections
import json
import os
import shutil
import statistics
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from svgplot import COLOURS, chart  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.path.join(ROOT, 'build/release-bench/apps/parzsweep')
KB = os.path.join(ROOT, 'build/release-bench/bench/bench_kernel')
PEER = os.path.join(ROOT, '../shared/peers/vtk_render.py')
SCENES = os.path.join(ROOT, '../shared/scenes')
ET = [1e-4, 1e-3, 1e-2, 3e-2]
SS = [1, 2, 4]
FILL_ET = [1e-2, 3e-2, 5e-2, 1e-1, 2e-1]  # render.termination_fill rows (segment_samples 1, both traversals)
TRAV = ['sweep', 'rays']
SD = [1, 0.5, 0.25, 0.125]
EXACT = ['zsweep', 'projected-tetrahedra', 'ray-cast']
BEGIN, END = '<!-- error_time:begin -->', '<!-- error_time:end -->'


def log(msg):
    print('error_time: ' + msg, file=sys.stderr, flush=True)


def pin():
    return ['taskset', '-c', '0'] if shutil.which('taskset') else []


def xvfb():
    return ['xvfb-run', '-a', '-s', '-screen 0 1280x1024x24'] if shutil.which('xvfb-run') else None


def run(cmd):
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit('error_time: failed (exit %d): %s\n%s' % (p.returncode, ' '.join(cmd), p.stderr[-2000:]))
    return p.stdout


def compare(image, ref, quantize=False):
    out = run([KB, '--compare', image, ref] + (['--quantize'] if quantize else []))
    d = json.loads(out.strip().splitlines()[-1])
    return d['rmse'], d['max_abs']


def last_json(text):
    return json.loads([l for l in text.splitlines() if l.startswith('{')][-1])


def measure(args):
    os.makedirs(args.work, exist_ok=True)
    rows_path = os.path.join(args.work, 'rows.jsonl')
    done = {}
    if os.path.exists(rows_path):
        for line in open(rows_path):
            if line.strip():
                r = json.loads(line)
                done[r['key']] = r
    rows_file = open(rows_path, 'a')

    def emit(row):
        done[row['key']] = row
        rows_file.write(json.dumps(row) + '\n')
        rows_file.flush()
        print(json.dumps(row), flush=True)

    x = xvfb() if not args.no_vtk else None
    if not args.no_vtk and (x is None or not os.path.exists(PEER)):
        log('SKIPPED VTK: ' + ('xvfb-run not found' if x is None else PEER + ' not found'))
        x = None
    for name in args.scenes:
        scene = os.path.join(SCENES, name + '.json')
        if not os.path.exists(scene):
            log('SKIPPED %s: %s not found' % (name, scene))
            continue
        for size in args.sizes:
            tag = '%s_%d' % (name, size)
            ref = os.path.join(args.work, 'reference_%s.exr' % tag)
            if not os.path.exists(ref):
                log('%s: converged reference at %dx%d' % (name, size, size))
                info = last_json(run([KB, '--reference-out', ref + '.part.exr', '--scene', scene, '--sizes', str(size)]))
                os.replace(ref + '.part.exr', ref)
                log('%s: reference took %.1f s' % (name, info['seconds']))
            cases = [(t, s, e, False) for t in TRAV for s in SS for e in ET]
            cases += [(t, 1, e, True) for t in TRAV for e in FILL_ET]
            for i, (t, s, e, fill) in enumerate(cases):
                key = 'parzsweep/%s/%s/ss%d/et%g%s' % (tag, t, s, e, '/fill' if fill else '')
                if key in done:
                    continue
                log('%s: parzsweep %d/%d: traversal %s, segment_samples %d, early_termination %g%s'
                    % (tag, i + 1, len(cases), t, s, e, ', termination_fill' if fill else ''))
                img = os.path.join(args.work, 'parz.exr')
                seconds = time_parzsweep(args, scene, size, t, s, e, img, fill)
                rmse, mx = compare(img, ref)
                rmse8, mx8 = compare(img, ref, quantize=True)
                emit(dict(bench='error_time', key=key, scene=name, size=size, renderer='parzsweep', traversal=t,
                          segment_samples=s, early_termination=e, termination_fill=fill, seconds=seconds, rmse=rmse,
                          max_abs=mx, rmse_8bit=rmse8, max_abs_8bit=mx8))
            if x is None:
                continue
            for sd in SD:
                key = 'vtk-fixedpoint/%s/sd%g' % (tag, sd)
                if key in done:
                    continue
                log('%s: VTK FixedPoint, sample distance %g' % (tag, sd))
                png = os.path.join(args.work, 'vtk.png')
                seconds = time_vtk(args, x, scene, size, sd, png)
                rmse8, mx8 = compare(png, ref)
                emit(dict(bench='error_time', key=key, scene=name, size=size, renderer='vtk-fixedpoint',
                          sample_distance=sd, seconds=seconds, rmse_8bit=rmse8, max_abs_8bit=mx8))
            retime_goals(args, x, scene, name, size, done, emit)
            if name != 'fuel' or size != 512:
                continue
            for m in EXACT:
                for all_cells in (False, True):
                    key = 'vtk-%s/%s/%s' % (m, tag, 'all' if all_cells else 'active')
                    if key in done:
                        continue
                    log('%s: VTK %s on the %s cells as tetrahedra' % (tag, m, 'all' if all_cells else 'active'))
                    png = os.path.join(args.work, 'vtk_exact.png')
                    v = last_json(run(pin() + x + ['/usr/bin/python3', os.path.join(ROOT, 'bench/vtk_exact.py'), scene,
                                                   '--mapper', m, '--size', str(size), '--frames', '1', '--out', png] +
                                      (['--all-cells'] if all_cells else [])))
                    rmse8, mx8 = compare(png, ref)
                    emit(dict(bench='error_time', key=key, scene=name, size=size, renderer='vtk-' + m,
                              cells='all' if all_cells else 'active', tetrahedra=v['tetrahedra'],
                              seconds=v['median_s'], first_s=v['first_s'], setup_s=v['setup_s'],
                              rmse_8bit=rmse8, max_abs_8bit=mx8))
    return list(done.values())


def time_parzsweep(args, scene, size, t, s, e, img, fill=False):
    """Median frame of one parzsweep setting, one thread on the pinned core."""
    rep = os.path.join(args.work, 'parz.json')
    run(pin() + [BIN, 'render', scene, '--threads', '1', '--repeat', str(args.frames), '--no-check',
                 '--set', 'image.width=%d' % size, '--set', 'image.height=%d' % size,
                 '--set', 'render.traversal="%s"' % t, '--set', 'render.segment_samples=%d' % s,
                 '--set', 'render.early_termination=%g' % e, '--set', 'render.termination_fill=%s' % str(fill).lower(),
                 '--out', img, '--report', rep])
    return json.load(open(rep))['frame_s_median']


def time_vtk(args, x, scene, size, sd, png):
    """Median frame of VTK FixedPoint at one sample distance, one thread on the pinned core."""
    v = last_json(run(pin() + x + ['/usr/bin/python3', PEER, scene, '--threads', '1', '--frames', str(args.frames),
                                   '--sample-distance', str(sd), '--set', 'image.width=%d' % size,
                                   '--set', 'image.height=%d' % size, '--out', png]))
    return v['median_s']


def goal_candidates(parz, v):
    """For one VTK point: per traversal, the fastest parzsweep setting (first pass) with lower 8-bit error."""
    better = [r for r in parz if r['rmse_8bit'] < v['rmse_8bit']]
    out = []
    for t in TRAV:
        mine = [r for r in better if r['traversal'] == t]
        if mine:
            out.append(min(mine, key=lambda r: r['seconds']))
    return out


def goal_settings(g):
    """The settings a goal round timed (older rounds stored only their candidates)."""
    return g.get('settings', [setting(c) for c in g['candidates']])


def retime_goals(args, x, scene, name, size, done, emit):
    """The goal check's pairs timed again, alternating: each round runs VTK at the sample distance and then
    the candidate parzsweep settings, so that the host's slow spells (here up to 2x for minutes) fall on
    both sides of a round's ratio instead of on one row of the first pass."""
    tag = '%s_%d' % (name, size)
    rows = [r for r in done.values() if r['scene'] == name and r['size'] == size]
    parz = [r for r in rows if r['renderer'] == 'parzsweep']
    for v in sorted((r for r in rows if r['renderer'] == 'vtk-fixedpoint'), key=lambda r: -r['sample_distance']):
        cands = goal_candidates(parz, v)
        if not cands:
            continue
        want = [setting(c) for c in cands]
        have = {g['round'] for g in rows if g['renderer'] == 'goal' and g['sample_distance'] == v['sample_distance']
                and goal_settings(g) == want}
        for rnd in range(args.goal_rounds):
            # a round counts for the settings it timed: a candidate added later (termination_fill)
            # times the pair again, and the new round replaces the old one under its key
            if rnd in have:
                continue
            key = 'goal/%s/sd%g/round%d' % (tag, v['sample_distance'], rnd)
            log('%s: goal pair, sample distance %g, round %d/%d' % (tag, v['sample_distance'], rnd + 1, args.goal_rounds))
            vtk_s = time_vtk(args, x, scene, size, v['sample_distance'], os.path.join(args.work, 'vtk.png'))
            timed = [dict(traversal=c['traversal'], segment_samples=c['segment_samples'],
                          early_termination=c['early_termination'], termination_fill=c.get('termination_fill', False),
                          seconds=time_parzsweep(args, scene, size, c['traversal'], c['segment_samples'],
                                                 c['early_termination'], os.path.join(args.work, 'parz.exr'),
                                                 c.get('termination_fill', False)))
                     for c in cands]
            emit(dict(bench='error_time', key=key, scene=name, size=size, renderer='goal', sample_distance=v['sample_distance'],
                      round=rnd, vtk_seconds=vtk_s, candidates=timed, settings=[setting(c) for c in cands]))


# ---- the document: tables and SVG charts --------------------------------------------------

def g3(v):
    return '%.3g' % v


def document(rows, doc, scenes, sizes):
    chart_dir = os.path.join(os.path.dirname(doc), 'error_time')
    os.makedirs(chart_dir, exist_ok=True)
    cmd = 'bench/error_time.py --doc docs/results.md'
    out = [BEGIN, '', '## Error against run time', '',
           'Regenerated by `%s` (about 45 minutes; `--sizes 512` alone about 15). One pinned core, one thread '
           'on both sides, every renderer one after the other in the same run. Time: median frame (parzsweep\'s '
           'includes its per-frame set-up; VTK\'s is a re-render with the mapper marked modified). Error: RMSE and '
           'max abs of the colour against the converged reference (the trilinear field sampled every 1/16 cell in '
           'double; halving that step moves the reference by 2e-6 RMS on fuel). parzsweep\'s float error is its EXR '
           'image; the 8-bit columns quantise it as its PNG writer does, the same resolution as VTK\'s images, so '
           'those compare like with like. The charts plot the 8-bit error of every renderer, and the float error of '
           'parzsweep\'s settings on their own. The tables and charts are one pass, every setting timed once; the '
           'goal lines (VTK FixedPoint against parzsweep) are timed again in alternating rounds, VTK at its sample '
           'distance and then the fastest lower-error setting of each traversal, and give the median of the '
           'rounds\' ratios: on this host a slow spell can double one row of the pass (VTK on mri_head at sample '
           'distance 1 read 0.226 s in one pass and 0.112 s in another).' % cmd, '']
    for name in scenes:
        for size in sizes:
            rs = [r for r in rows if r['scene'] == name and r['size'] == size]
            parz = [r for r in rs if r['renderer'] == 'parzsweep']
            if not parz:
                continue
            vtk = sorted((r for r in rs if r['renderer'] == 'vtk-fixedpoint'), key=lambda r: -r['sample_distance'])
            exact = [r for r in rs if r['renderer'].startswith('vtk-') and r['renderer'] != 'vtk-fixedpoint']
            out += ['### %s, %dx%d' % (name, size, size), '']
            goal = [r for r in rs if r['renderer'] == 'goal']
            out += goals(parz, vtk, exact, goal)
            # charts
            series8, seriesf = [], []
            kinds = [(t, s, False) for t in TRAV for s in SS] + [(t, 1, True) for t in TRAV]
            for i, (t, s, fill) in enumerate(kinds):
                pts = [r for r in parz if r['traversal'] == t and r['segment_samples'] == s
                       and r.get('termination_fill', False) == fill]
                if not pts:
                    continue
                # the fill's two series share the last colour, dashed for rays as the others are
                c = COLOURS[i] if not fill else COLOURS[9]
                label = '%s, %d sample%s%s' % (t, s, 's' if s > 1 else '', ', fill' if fill else '')
                series8.append((label, c, t == 'rays', [(r['seconds'], r['rmse_8bit']) for r in pts], 'line'))
                seriesf.append((label, c, t == 'rays', [(r['seconds'], r['rmse']) for r in pts], 'line'))
            if vtk:
                series8.append(('VTK FixedPoint', 'black', False, [(r['seconds'], r['rmse_8bit']) for r in vtk], 'line'))
            for j, m in enumerate(EXACT):
                pts = [r for r in exact if r['renderer'] == 'vtk-' + m]
                if pts:
                    series8.append(('VTK ' + m, COLOURS[6 + j], False, [(r['seconds'], r['rmse_8bit']) for r in pts], 'squares'))
            for kind, series, what in (('8bit', series8, 'RMSE, 8-bit images'), ('float', seriesf, 'RMSE, float images (parzsweep)')):
                svg = chart(series, '%s %dx%d: %s against time' % (name, size, size, what),
                            'seconds per frame (one thread)', what, logx=True, logy=True)
                if svg:
                    fn = '%s_%d_%s.svg' % (name, size, kind)
                    open(os.path.join(chart_dir, fn), 'w').write(svg)
                    out += ['![%s %d %s](error_time/%s)' % (name, size, kind, fn), '']
            out += ['<details><summary>every row</summary>', '',
                    '| renderer | setting | seconds | RMSE float | max float | RMSE 8-bit | max 8-bit |',
                    '|---|---|---|---|---|---|---|']
            for r in sorted(parz, key=lambda r: (r['traversal'], r.get('termination_fill', False), r['segment_samples'],
                                                 r['early_termination'])):
                out.append('| parzsweep %s | segment_samples %d, early_termination %g%s | %s | %s | %s | %s | %s |'
                           % (r['traversal'], r['segment_samples'], r['early_termination'],
                              ', termination_fill' if r.get('termination_fill') else '', g3(r['seconds']),
                              g3(r['rmse']), g3(r['max_abs']), g3(r['rmse_8bit']), g3(r['max_abs_8bit'])))
            for r in vtk:
                out.append('| VTK FixedPoint | sample distance %g | %s | | | %s | %s |'
                           % (r['sample_distance'], g3(r['seconds']), g3(r['rmse_8bit']), g3(r['max_abs_8bit'])))
            for r in exact:
                out.append('| VTK %s | %s cells, %d tetrahedra (first frame %s s) | %s | | | %s | %s |'
                           % (r['renderer'][4:], r['cells'], r['tetrahedra'], g3(r['first_s']), g3(r['seconds']),
                              g3(r['rmse_8bit']), g3(r['max_abs_8bit'])))
            out += ['', '</details>', '']
    out.append(END)
    text = open(doc).read() if os.path.exists(doc) else '# Results\n'
    section = '\n'.join(out)
    if BEGIN in text and END in text:
        text = text[:text.index(BEGIN)] + section + text[text.index(END) + len(END):]
    else:
        text = text.rstrip('\n') + '\n\n' + section + '\n'
    tmp = doc + '.tmp'
    open(tmp, 'w').write(text)
    os.replace(tmp, doc)
    log('wrote %s and %s/' % (doc, chart_dir))


def setting(r):
    return '%s, %d sample%s, early_termination %g%s' % (r['traversal'], r['segment_samples'],
                                                        's' if r['segment_samples'] > 1 else '', r['early_termination'],
                                                        ', termination_fill' if r.get('termination_fill') else '')


def goals(parz, vtk, exact, goal):
    """The issue's goals, checked on this scene's rows."""
    out = []
    best = min(parz, key=lambda r: r['rmse'])
    out.append('- Lowest float RMSE: %s at %s (%s s); the default setting (sweep, 1 sample, 1e-4): %s.'
               % (g3(best['rmse']), setting(best), g3(best['seconds']),
                  next((g3(r['rmse']) for r in parz if r['traversal'] == 'sweep' and r['segment_samples'] == 1
                        and r['early_termination'] == 1e-4), 'not run')))
    for v in vtk:
        cands = goal_candidates(parz, v)
        if not cands:
            out.append('- VTK FixedPoint at sample distance %g (%s s, 8-bit RMSE %s): no parzsweep setting has lower error.'
                       % (v['sample_distance'], g3(v['seconds']), g3(v['rmse_8bit'])))
            continue
        f = min(cands, key=lambda r: r['seconds'])
        first = f['seconds'] / v['seconds']
        want = [setting(c) for c in cands]  # the rounds that timed this pass's candidates
        rounds = sorted((g for g in goal if g['sample_distance'] == v['sample_distance'] and goal_settings(g) == want),
                        key=lambda g: g['round'])
        if not rounds:
            out.append('- VTK FixedPoint at sample distance %g (%s s, 8-bit RMSE %s): the fastest parzsweep setting with '
                       'lower error is %s, %s s (8-bit RMSE %s): **%.2fx VTK\'s time** (one pass, not re-timed).'
                       % (v['sample_distance'], g3(v['seconds']), g3(v['rmse_8bit']), setting(f), g3(f['seconds']),
                          g3(f['rmse_8bit']), first))
            continue
        ratios = [min(c['seconds'] for c in g['candidates']) / g['vtk_seconds'] for g in rounds]
        wins = collections.Counter(setting(min(g['candidates'], key=lambda c: c['seconds'])) for g in rounds)
        won = wins.most_common(1)[0][0]
        # the rounds' settings are this pass's candidates, unless rows were measured again since
        rmse8 = next((r['rmse_8bit'] for r in parz if setting(r) == won), float('nan'))
        out.append('- VTK FixedPoint at sample distance %g (8-bit RMSE %s): the fastest parzsweep setting with lower error '
                   'is %s (8-bit RMSE %s): **%.2fx VTK\'s time**, the median of %d alternating rounds (%s; VTK %s s, '
                   'parzsweep %s s; the first pass read %.2fx).'
                   % (v['sample_distance'], g3(v['rmse_8bit']), won, g3(rmse8), statistics.median(ratios), len(rounds),
                      ', '.join('%.2f' % q for q in ratios), g3(statistics.median(g['vtk_seconds'] for g in rounds)),
                      g3(statistics.median(min(c['seconds'] for c in g['candidates']) for g in rounds)), first))
    for e in exact:
        better = [r for r in parz if r['rmse_8bit'] < e['rmse_8bit']]
        if better:
            f = min(better, key=lambda r: r['seconds'])
            out.append('- VTK %s on the %s cells (%d tetrahedra; %s s, 8-bit RMSE %s): parzsweep at %s takes %s s with '
                       'lower error: **%.0fx faster**.'
                       % (e['renderer'][4:], e['cells'], e['tetrahedra'], g3(e['seconds']), g3(e['rmse_8bit']), setting(f),
                          g3(f['seconds']), e['seconds'] / f['seconds']))
    out.append('')
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--scenes', nargs='+', default=['fuel', 'lobster', 'cthead', 'mri_head'])
    ap.add_argument('--sizes', nargs='+', type=int, default=[512, 1024])
    ap.add_argument('--frames', type=int, default=3, help='timed frames per row (median)')
    ap.add_argument('--work', default=os.path.join(ROOT, 'build/error_time'))
    ap.add_argument('--no-vtk', action='store_true', help='parzsweep rows only')
    ap.add_argument('--goal-rounds', type=int, default=3,
                    help='rounds of the goal pairs timed again, alternating VTK and parzsweep (0: none)')
    ap.add_argument('--doc', default='', help='regenerate the error_time section of this Markdown file')
    args = ap.parse_args()
    for b in (BIN, KB):
        if not os.access(b, os.X_OK):
            sys.exit('error_time: %s not found; build first: cmake --preset release-bench && '
                     'cmake --build --preset release-bench' % b)
    rows = measure(args)
    if args.doc:
        document(rows, args.doc, args.scenes, args.sizes)


if __name__ == '__main__':
    main()
