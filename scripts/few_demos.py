#!/usr/bin/env python3
"""The few-demonstration checks of EVALUATION.md (issue 13).

    scripts/few_demos.py BIN SELECTION reaches|strokes SEEDS [RIGHT_ARM.csv] [WORKDIR]

reaches: for each seed, `cv --subset 6 --folds 6` (leave-one-out over 6 reaches
drawn by the seed) on the segmented right-arm reaches; strokes: for each seed
and each of the 8 strokes, `synth --class strokes --samples 6` and leave-one-out
`cv`. Per class, the held-out errors of all seeds are pooled: the mean of the
per-seed means (every seed has 6 folds) and the worst fold, for the model and
both baselines, and whether the model's mean and worst are no worse than the
better baseline's. Standard library only.
"""
import json, os, subprocess, sys
B = sys.argv[1]; sel = sys.argv[2]; which = sys.argv[3]; seeds = [int(x) for x in sys.argv[4].split(',')]
RIGHT = sys.argv[5] if len(sys.argv) > 5 else 'right.csv'
WORK = sys.argv[6] if len(sys.argv) > 6 else 'strokes'
os.makedirs(WORK, exist_ok=True)
def cv(args):
    out = subprocess.run([B, 'cv', '--json', '--quiet', '--selection', sel] + args, capture_output=True, text=True)
    if out.returncode != 0: print(out.stderr); sys.exit(1)
    return json.loads(out.stdout)
pool = {}
shapes = ['reach'] if which == 'reaches' else ['c','s','wave','loop','u','hook','spiral','zigzag']
for s in seeds:
    for sh in shapes:
        if which == 'reaches':
            a = ['--demos', RIGHT, '--chain', 'R_shoulder,R_elbow,R_wrist', '--subset', '6', '--folds', '6', '--seed', str(s)]
        else:
            f = os.path.join(WORK, f'{sh}{s}.csv')
            subprocess.run([B, 'synth', '--class', 'strokes', '--stroke', sh, '--samples', '6', '--seed', str(s), '--out', f], capture_output=True, check=True)
            a = ['--demos', f, '--folds', '6', '--seed', str(s), '--samples', '100', '--kind', 'points']
        r = cv(a)
        p = pool.setdefault(sh, {'model': [], 'mean_fit': [], 'nearest': [], 'methods': {}})
        for k, src in [('model', r['model']), ('mean_fit', r['baselines']['mean_fit']), ('nearest', r['baselines']['nearest'])]:
            p[k].append((src['mean_error'], src['max_error'], src['median_error']))
        for m, c in r['methods'].items(): p['methods'][m] = p['methods'].get(m, 0) + c
for sh, p in pool.items():
    line = [sh]
    stats = {}
    for k in ['model', 'mean_fit', 'nearest']:
        mean = sum(x[0] for x in p[k]) / len(p[k]); worst = max(x[1] for x in p[k])
        stats[k] = (mean, worst)
        line.append(f"{k} {mean:.4f} (worst {worst:.4f})")
    better = min(('mean_fit', 'nearest'), key=lambda k: stats[k][0])
    ok = stats['model'][0] <= stats[better][0] + 1e-9 and stats['model'][1] <= stats[better][1] + 1e-9
    line.append(('OK' if ok else 'NOT MET') + f" vs {better}; " + json.dumps(p['methods']))
    print(' | '.join(line), flush=True)
