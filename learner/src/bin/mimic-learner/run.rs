//! What each subcommand of `mimic-learner` does.

// `DemoError`s carry the offending file location by value, on the cold path of
// reading a file; their size does not matter (as in `demos`).
#![allow(clippy::result_large_err)]

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, anyhow};
use mimic_human::demos::{
    self, ConstraintTable, DemoSet, GapOptions, GapReport, PointDemo, ReadOptions, SegmentOptions,
};
use mimic_human::human::{Components, ShapeOptions};
use mimic_human::model::body::BodyOptions;
use mimic_human::model::eval::{self, CvReport};
use mimic_human::model::{
    Endpoints, FitOptions, GenerateRequest, HumanModel, Method, Selection, Trajectory,
};
use mimic_human::synth::strokes::{Stroke, StrokeOptions, strokes};
use mimic_human::synth::{self, MovementClass, SynthOptions};
use nalgebra::Vector3;

use crate::args::{
    BodyArgs, ClassArg, Cli, Command, CvArgs, DataArgs, EndpointsArg, EvalArgs, FitArgs, GapArgs,
    GenerateArgs, KindArg, ModesArgs, SegmentArgs, SelectionArg, SynthArgs,
};
use crate::failure::{Code, Failure, INPUT, MODEL, OUTPUT, Result, USAGE, usage};

/// Runs the command.
pub fn run(cli: &Cli) -> Result<()> {
    match &cli.command {
        Command::Fit(a) => fit(a),
        Command::Generate(a) => generate(a),
        Command::Cv(a) => cv(a),
        Command::Synth(a) => synth_cmd(a),
        Command::Eval(a) => eval_cmd(a),
        Command::Segment(a) => segment(a),
        Command::Modes(a) => modes(a),
        Command::Transfer(a) => crate::transfer::transfer(a),
        Command::Feed(a) => crate::transfer::feed(a),
        Command::ImageModel(a) => crate::transfer::image_model(a),
        Command::TransferEval(a) => crate::transfer::eval(a),
    }
}

/// The comment lines at the top of a CSV file (without `#`).
fn comments(path: &Path) -> Vec<String> {
    let Ok(f) = std::fs::File::open(path) else {
        return Vec::new();
    };
    BufReader::new(f)
        .lines()
        .map_while(std::result::Result::ok)
        .take_while(|l| l.trim().is_empty() || l.starts_with('#'))
        .filter_map(|l| l.strip_prefix('#').map(|s| s.trim().to_owned()))
        .collect()
}

/// The SYNTHETIC label of a file, and its unit (`positions in X`).
fn label(path: &Path) -> (Option<String>, Option<String>) {
    let c = comments(path);
    let synthetic = c.iter().find(|l| l.contains("SYNTHETIC")).cloned();
    let unit = c.iter().find_map(|l| {
        l.split("positions in ")
            .nth(1)
            .map(|u| u.split([',', ' ']).next().unwrap_or("").to_owned())
            .filter(|u| !u.is_empty())
    });
    (synthetic, unit)
}

fn read_opts(fps: Option<f64>, gaps: &GapArgs) -> Result<ReadOptions> {
    let opts = match fps {
        Some(f) if !(f > 0.0 && f.is_finite()) => {
            return Err(usage(format!("--fps {f} is not a positive frame rate")));
        }
        Some(f) => ReadOptions::with_fps(f),
        None => ReadOptions::default(),
    };
    Ok(ReadOptions {
        gaps: GapOptions {
            zero_is_missing: gaps.zero_is_missing,
            max_gap: gaps.max_gap,
        },
        ..opts
    })
}

/// Reads demos file `path`; says on stderr what was done about drop-outs, if
/// anything.
fn read_demos(path: &Path, opts: &ReadOptions) -> Result<(DemoSet, GapReport)> {
    let (set, gaps) = demos::read_demos_csv_with_report(path, opts).code(INPUT)?;
    if !gaps.is_clean() {
        eprintln!("mimic-learner: {}: {gaps}", path.display());
    }
    Ok((set, gaps))
}

/// The read options of the shared data flags: with --chain, only its joints
/// count for drop-outs.
fn data_read_opts(d: &DataArgs) -> Result<ReadOptions> {
    let opts = read_opts(d.fps, &d.gaps)?;
    Ok(match &d.chain {
        Some(s) => {
            let mut joints = parse_chain(s)?.concat();
            // The body frame's joints are read too.
            if let Some(f) = &d.body.body_frame {
                for j in f.split(',').map(str::trim) {
                    if !joints.iter().any(|k| k == j) {
                        joints.push(j.to_owned());
                    }
                }
            }
            opts.with_joints(&joints)
        }
        None => opts,
    })
}

/// A report as JSON with what was done about drop-outs as `gaps`, after the
/// report's own fields.
fn with_gaps<T: serde::Serialize>(report: &T, gaps: &GapReport) -> Result<String> {
    #[derive(serde::Serialize)]
    struct WithGaps<'a, T> {
        #[serde(flatten)]
        report: &'a T,
        gaps: &'a GapReport,
    }
    serde_json::to_string(&WithGaps { report, gaps }).code(OUTPUT)
}

fn parse_chain(spec: &str) -> Result<Vec<Vec<String>>> {
    let branches: Vec<Vec<String>> = spec
        .split('/')
        .map(|b| b.split(',').map(|j| j.trim().to_owned()).collect())
        .collect();
    if branches.iter().flatten().any(String::is_empty) {
        return Err(usage(format!(
            "--chain `{spec}` has an empty joint name (expected e.g. shoulder,elbow,wrist)"
        )));
    }
    Ok(branches)
}

/// Demos, constraints and fit options from the shared data flags.
fn load(d: &DataArgs) -> Result<(DemoSet, Option<ConstraintTable>, FitOptions)> {
    load_reporting(d).map(|(set, constraints, opts, _)| (set, constraints, opts))
}

/// [`load`], with what was done about drop-outs.
fn load_reporting(
    d: &DataArgs,
) -> Result<(DemoSet, Option<ConstraintTable>, FitOptions, GapReport)> {
    let (set, gaps) = read_demos(&d.demos, &data_read_opts(d)?)?;
    if set.is_empty() {
        return Err(Failure {
            code: INPUT,
            error: anyhow!("{} holds no demonstrations", d.demos.display()),
        });
    }
    let chain = match &d.chain {
        Some(s) => parse_chain(s)?,
        None => Vec::new(),
    };
    let set = match (d.kind, set) {
        (Some(KindArg::Points), DemoSet::Chains(c)) => {
            // The track of the last joint of --chain (or the file's last).
            let joint = chain
                .iter()
                .flatten()
                .last()
                .cloned()
                .or_else(|| c.first().and_then(|c| c.joints.last().cloned()))
                .unwrap_or_default();
            let points = c
                .iter()
                .map(|c| {
                    let j = c.joint_index(&joint)?;
                    Ok(PointDemo {
                        id: c.id.clone(),
                        dim: 3,
                        t: c.t.clone(),
                        points: c.track(j),
                    })
                })
                .collect::<std::result::Result<Vec<_>, demos::DemoError>>()
                .code(INPUT)?;
            DemoSet::Points(points)
        }
        (Some(KindArg::Chain), DemoSet::Points(_)) => {
            return Err(usage(format!(
                "--kind chain: {} is a points file (demo,t,x,y[,z]); a chain file has a joint column",
                d.demos.display()
            )));
        }
        (_, s) => s,
    };
    let constraints = match &d.constraints {
        Some(p) => Some(demos::read_constraints_csv(p).code(INPUT)?),
        None => None,
    };
    if !(d.explained > 0.0 && d.explained <= 1.0) {
        return Err(usage(format!(
            "--explained {} is not in (0, 1]",
            d.explained
        )));
    }
    if d.samples < 2 {
        return Err(usage(format!("--samples {} is below 2", d.samples)));
    }
    if d.inner_folds < 2 {
        return Err(usage(format!("--inner-folds {} is below 2", d.inner_folds)));
    }
    let (synthetic, unit) = label(&d.demos);
    let opts = FitOptions {
        shape: ShapeOptions {
            samples: d.samples,
            components: Components::Explained(d.explained),
            ..ShapeOptions::default()
        },
        chain,
        endpoints: match d.endpoints {
            EndpointsArg::Auto => Endpoints::Auto,
            EndpointsArg::Always => Endpoints::Always,
            EndpointsArg::Never => Endpoints::Never,
        },
        inner_folds: d.inner_folds,
        synthetic,
        unit: d
            .unit
            .clone()
            .or(unit)
            .unwrap_or_else(|| "units".to_owned()),
        body: body_options(&d.body)?,
        selection: match d.selection {
            SelectionArg::Paper => Selection::Paper,
            SelectionArg::Search => Selection::Search,
            SelectionArg::Guarded => Selection::Guarded,
        },
        ..FitOptions::default()
    };
    Ok((set, constraints, opts, gaps))
}

fn parse_up(text: &str) -> Result<[f64; 3]> {
    let up: Vec<f64> = text
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|e| usage(format!("--up `{text}` is not X,Y,Z ({e})")))?;
    match up.as_slice() {
        [x, y, z] => Ok([*x, *y, *z]),
        _ => Err(usage(format!("--up `{text}` is not X,Y,Z"))),
    }
}

fn body_options(b: &BodyArgs) -> Result<Option<BodyOptions>> {
    if b.body_frame.is_none() && !b.body_scale && !b.mirror {
        return Ok(None);
    }
    let frame = match &b.body_frame {
        None => None,
        Some(s) => match s.split(',').map(str::trim).collect::<Vec<_>>().as_slice() {
            [a, c] if !a.is_empty() && !c.is_empty() => Some(((*a).to_owned(), (*c).to_owned())),
            _ => {
                return Err(usage(format!(
                    "--body-frame `{s}` is not two joints J1,J2 (e.g. L_shoulder,R_shoulder)"
                )));
            }
        },
    };
    let opts = BodyOptions {
        frame,
        up: parse_up(&b.up)?,
        scale: b.body_scale,
        mirror: b.mirror,
    };
    opts.validate().map_err(usage)?;
    Ok(Some(opts))
}

fn write_file(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text)
        .with_context(|| format!("writing {}", path.display()))
        .code(OUTPUT)
}

fn fit(a: &FitArgs) -> Result<()> {
    let (set, table, opts) = load(&a.data)?;
    let model = HumanModel::fit(&set, table.as_ref(), &opts, a.data.seed)
        .with_context(|| format!("fitting {}", a.data.demos.display()))
        .code(MODEL)?;
    write_file(&a.out, &model.to_json().code(MODEL)?)?;
    eprintln!(
        "mimic-learner: fitted {} {} demos{}: {} PCA components ({:.1} % of the variance), {} DCS units, constraints {}; wrote {}",
        set.len(),
        if model.joints.is_empty() {
            "point"
        } else {
            "chain"
        },
        if model.synthetic.is_some() {
            " (SYNTHETIC)"
        } else {
            ""
        },
        model.shape.pca.len(),
        100.0 * model.shape.pca.explained_total(),
        model.dcs.len(),
        model.constraint_names().join(","),
        a.out.display()
    );
    match &model.guard {
        Some(g) => {
            eprintln!("mimic-learner: selection: {}", g.reason);
            if g.spacing > 0.0 {
                eprintln!(
                    "mimic-learner: the DCS is bounded to the training coefficients and blended into the nearest training demo beyond {:.3} (normalised constraint distance; fully at {:.3})",
                    g.spacing,
                    2.0 * g.spacing
                );
            }
        }
        None => eprintln!(
            "mimic-learner: selection: {:?}: the DCS generates, unbounded",
            opts.selection
        ),
    }
    Ok(())
}

fn read_model(path: &Path) -> Result<HumanModel> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading {}", path.display()))
        .code(INPUT)?;
    HumanModel::from_json(&text)
        .with_context(|| format!("model {}", path.display()))
        .code(INPUT)
}

fn parse_points(flag: &str, text: &str, dim: usize) -> Result<Vec<Vector3<f64>>> {
    text.split(';')
        .map(|p| {
            let v: Vec<f64> = p
                .split(',')
                .map(|x| x.trim().parse::<f64>())
                .collect::<std::result::Result<_, _>>()
                .map_err(|e| usage(format!("--{flag} `{text}`: `{p}` is not X,Y[,Z] ({e})")))?;
            match v.as_slice() {
                [x, y] if dim == 2 => Ok(Vector3::new(*x, *y, 0.0)),
                [x, y, z] => Ok(Vector3::new(*x, *y, *z)),
                _ => Err(usage(format!(
                    "--{flag} `{text}`: `{p}` has {} coordinates, the model is {dim}D",
                    v.len()
                ))),
            }
        })
        .collect()
}

fn generate(a: &GenerateArgs) -> Result<()> {
    let model = read_model(&a.model)?;
    let mut constraints = BTreeMap::new();
    for c in &a.constraints {
        let (n, v) = c
            .split_once('=')
            .ok_or_else(|| usage(format!("--constraint `{c}` is not NAME=VALUE")))?;
        let v: f64 = v
            .trim()
            .parse()
            .map_err(|e| usage(format!("--constraint `{c}`: `{v}` is not a number ({e})")))?;
        constraints.insert(n.trim().to_owned(), v);
    }
    let req = GenerateRequest {
        start: parse_points("start", &a.start, model.dim)?,
        end: parse_points("end", &a.end, model.dim)?,
        constraints,
        samples: a.samples,
    };
    let method = match a.method.as_deref() {
        None => model.method(),
        Some("dcs") => Method::Dcs,
        Some("mean-fit") => Method::MeanFit,
        Some("nearest") => Method::Nearest,
        Some(m) => {
            return Err(usage(format!(
                "--method `{m}` is not dcs, mean-fit or nearest"
            )));
        }
    };
    if model.options.body.is_some() {
        eprintln!(
            "mimic-learner: this model was fitted in the body frame (--body-frame/--body-scale/--mirror): --start, --end and the output are in it (origin at the chain's base, in units of the chain's length with --body-scale)"
        );
    }
    let g = model.generate_with(method, &req).code(MODEL)?;
    for w in &g.warnings {
        eprintln!("mimic-learner: warning: {w}");
    }
    let outside = model
        .constraints
        .iter()
        .zip(&g.inputs)
        .any(|(c, v)| *v < c.min || *v > c.max);
    if outside {
        eprintln!(
            "mimic-learner: the nearest training demo is `{}`, at distance {:.3} (normalised constraints){}",
            g.nearest.demo,
            g.nearest.distance,
            if g.blend > 0.0 {
                format!("; the DCS gave way to its shape by {:.2}", g.blend)
            } else {
                String::new()
            }
        );
    }
    let mut head = vec![format!(
        "generated by mimic-learner from {} ({method:?})",
        a.model.display()
    )];
    if let Some(s) = &model.synthetic {
        head.push(format!("trained on {s}"));
    }
    let heads: Vec<&str> = head.iter().map(String::as_str).collect();
    match &g.demo {
        Trajectory::Chain(c) => {
            demos::write_chains_csv(&a.out, std::slice::from_ref(c), &heads).code(OUTPUT)?;
        }
        Trajectory::Points(p) => {
            let mut text = String::new();
            for h in &heads {
                text.push_str(&format!("# {h}\n"));
            }
            text.push_str(if p.dim == 3 { "t,x,y,z\n" } else { "t,x,y\n" });
            for (t, q) in p.t.iter().zip(&p.points) {
                if p.dim == 3 {
                    text.push_str(&format!("{t},{},{},{}\n", q.x, q.y, q.z));
                } else {
                    text.push_str(&format!("{t},{},{}\n", q.x, q.y));
                }
            }
            write_file(&a.out, &text)?;
        }
    }
    if a.json {
        let constraints: serde_json::Map<String, serde_json::Value> = model
            .constraints
            .iter()
            .zip(&g.inputs)
            .map(|(c, v)| (c.name.clone(), serde_json::json!(v)))
            .collect();
        let j = serde_json::json!({
            "out": a.out.display().to_string(),
            "method": g.method.name(),
            "warnings": g.warnings,
            "constraints": constraints,
            "outside_training": outside,
            "nearest_training": g.nearest,
            "blend": g.blend,
        });
        print_out(&format!("{j}\n"))?;
    }
    Ok(())
}

/// `text` on stdout. A reader that has gone (`| head`) is not an error: a
/// filter's output that nobody reads is simply dropped, as other Unix tools
/// do; any other failure to write is exit 4.
fn print_out(text: &str) -> Result<()> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => other.context("writing to stdout").code(OUTPUT),
    }
}

/// The truth file to use: given, or `<stem>.truth.csv` beside synthetic demos.
fn truth_path(demos: &Path, given: Option<&PathBuf>) -> Option<PathBuf> {
    if let Some(p) = given {
        return Some(p.clone());
    }
    label(demos).0?;
    let p = demos.with_extension("truth.csv");
    p.exists().then(|| {
        eprintln!("mimic-learner: using the noise-free truth {}", p.display());
        p
    })
}

fn print_report(r: &CvReport, json: bool, gaps: &GapReport) -> Result<()> {
    let text = if json {
        with_gaps(r, gaps)?
    } else {
        let mut s = String::new();
        if let Some(l) = &r.synthetic {
            s.push_str(&format!("{l}\n"));
        }
        s.push_str(&format!(
            "{} tests ({} demos, {} folds x {} repeats), constraints {}\n",
            r.tests,
            r.demos,
            r.folds,
            r.repeats,
            r.constraints.join(",")
        ));
        let line = |name: &str, e: &eval::ErrorStats| {
            format!(
                "{name:<12} {:.3} ± {:.3} {} (median {:.3}, p90 {:.3}, worst {:.3})\n",
                e.mean_error, e.std_error, r.unit, e.median_error, e.p90_error, e.max_error
            )
        };
        let chose: Vec<String> = r.methods.iter().map(|(m, k)| format!("{m} {k}")).collect();
        s.push_str(&line("model:", &r.model));
        s.push_str(&line("mean_fit:", &r.baselines.mean_fit));
        s.push_str(&line("nearest:", &r.baselines.nearest));
        s.push_str(&format!("the model generated by: {}\n", chose.join(", ")));
        if let Some(t) = &r.truth_error {
            s.push_str(&format!(
                "against the noise-free truth: model {:.3} ± {:.3}, mean_fit {:.3}, nearest {:.3}, noisy demos {:.3} {}\n",
                t.mean_error,
                t.std_error,
                t.baselines.mean_fit.mean_error,
                t.baselines.nearest.mean_error,
                t.noise.mean_error,
                r.unit
            ));
        }
        if let Some(g) = &r.grasp {
            s.push_str(&format!(
                "grasp RMSE: tip distance model {:.2} px, mean_fit {:.2}, nearest {:.2}; index direction model {:.2}°, mean_fit {:.2}, nearest {:.2}\n",
                g.tip_distance_rmse_px,
                g.baselines.mean_fit.tip_distance_rmse_px,
                g.baselines.nearest.tip_distance_rmse_px,
                g.index_direction_rmse_deg,
                g.baselines.mean_fit.index_direction_rmse_deg,
                g.baselines.nearest.index_direction_rmse_deg,
            ));
            if let Some(t) = &g.truth {
                s.push_str(&format!(
                    "grasp RMSE against the truth: tip distance model {:.2} px, mean_fit {:.2}, nearest {:.2}, noisy demos {:.2}; index direction model {:.2}°, mean_fit {:.2}, nearest {:.2}, noisy demos {:.2}\n",
                    t.model.tip_distance_rmse_px,
                    t.baselines.mean_fit.tip_distance_rmse_px,
                    t.baselines.nearest.tip_distance_rmse_px,
                    t.noise.tip_distance_rmse_px,
                    t.model.index_direction_rmse_deg,
                    t.baselines.mean_fit.index_direction_rmse_deg,
                    t.baselines.nearest.index_direction_rmse_deg,
                    t.noise.index_direction_rmse_deg,
                ));
            }
        }
        let ex: Vec<String> = r
            .explained
            .iter()
            .take(5)
            .map(|e| format!("{:.1} %", 100.0 * e))
            .collect();
        s.push_str(&format!(
            "DCS units {:.1} (min {}, max {}); PCA components {} (folds {:.1}, {}-{}), first explain {}",
            r.neurons.mean,
            r.neurons.min,
            r.neurons.max,
            r.components,
            r.fold_components.mean,
            r.fold_components.min,
            r.fold_components.max,
            ex.join(", ")
        ));
        s
    };
    print_out(&format!("{text}\n"))
}

fn cv(a: &CvArgs) -> Result<()> {
    let (set, table, opts, gaps) = load_reporting(&a.data)?;
    let set = match a.subset {
        None => set,
        Some(k) if (3..=set.len()).contains(&k) => eval::draw(&set, k, a.data.seed),
        Some(k) => {
            return Err(usage(format!(
                "--subset {k} is not in 3..={} (the demos in {})",
                set.len(),
                a.data.demos.display()
            )));
        }
    };
    let truth = match truth_path(&a.data.demos, a.truth.as_ref()) {
        Some(p) => Some(read_demos(&p, &data_read_opts(&a.data)?)?.0),
        None => None,
    };
    let quiet = a.quiet;
    let mut progress = |done: usize, total: usize| {
        if !quiet {
            eprintln!("mimic-learner: cv fold {done}/{total}");
        }
    };
    let r = eval::cross_validate(
        &set,
        table.as_ref(),
        truth.as_ref(),
        &opts,
        a.folds,
        a.repeats,
        a.data.seed,
        &mut progress,
    )
    .with_context(|| format!("cross-validating {}", a.data.demos.display()))
    .code(MODEL)?;
    print_report(&r, a.json, &gaps)
}

fn synth_strokes(a: &SynthArgs) -> Result<()> {
    let Some(name) = &a.stroke else {
        return Err(usage(format!(
            "--class strokes needs --stroke NAME ({})",
            Stroke::ALL.map(Stroke::name).join(", ")
        )));
    };
    if a.fps.is_some() {
        return Err(usage("--fps does not apply to strokes (30 frames/s)"));
    }
    let s = strokes(&StrokeOptions {
        stroke: Stroke::from_name(name).code(USAGE)?,
        count: a.samples,
        seed: a.seed,
        noise: a.noise.unwrap_or(0.005),
    })
    .code(USAGE)?;
    let mut heads: Vec<&str> = s.comments.iter().map(String::as_str).collect();
    demos::write_points_csv(&a.out, &s.demos, &heads).code(OUTPUT)?;
    let tpath = a.out.with_extension("truth.csv");
    heads.push("NOISE-FREE TRUTH of the demos of the same ids");
    demos::write_points_csv(&tpath, &s.truth, &heads).code(OUTPUT)?;
    eprintln!(
        "mimic-learner: wrote {} SYNTHETIC `{name}` strokes to {}, noise-free truth to {}",
        s.demos.len(),
        a.out.display(),
        tpath.display()
    );
    Ok(())
}

fn synth_cmd(a: &SynthArgs) -> Result<()> {
    let class = match a.class {
        ClassArg::Free => MovementClass::Free,
        ClassArg::Obstacle => MovementClass::Obstacle,
        ClassArg::Grasp => MovementClass::Grasp,
        ClassArg::Strokes => return synth_strokes(a),
    };
    if a.stroke.is_some() {
        return Err(usage("--stroke is only for --class strokes"));
    }
    let opts = SynthOptions {
        class,
        count: a.samples,
        seed: a.seed,
        noise_deg: a
            .noise
            .unwrap_or(mimic_human::synth::PAPER_TRACKER_NOISE_DEG),
        fps: a.fps,
    };
    let s = synth::generate(&opts).code(USAGE)?;
    let c = s.comments();
    let mut heads: Vec<&str> = c.iter().map(String::as_str).collect();
    demos::write_chains_csv(&a.out, &s.demos, &heads).code(OUTPUT)?;
    let cpath = a.out.with_extension("constraints.csv");
    demos::write_constraints_csv(&cpath, &s.constraints, &heads).code(OUTPUT)?;
    let tpath = a.out.with_extension("truth.csv");
    heads.push("NOISE-FREE TRUTH of the demos of the same ids");
    demos::write_chains_csv(&tpath, &s.truth, &heads).code(OUTPUT)?;
    eprintln!(
        "mimic-learner: wrote {} SYNTHETIC {} demos to {}, constraints ({}) to {}, noise-free truth to {}",
        s.demos.len(),
        opts.class,
        a.out.display(),
        s.constraints.names.join(","),
        cpath.display(),
        tpath.display()
    );
    Ok(())
}

fn eval_cmd(a: &EvalArgs) -> Result<()> {
    let mut model = read_model(&a.model)?;
    if a.mirror {
        if model.joints.is_empty() {
            return Err(usage("--mirror is for chain models"));
        }
        model.options.body.get_or_insert_with(|| BodyOptions {
            scale: false,
            ..BodyOptions::default()
        });
        if let Some(b) = model.options.body.as_mut() {
            b.mirror = !b.mirror;
        }
    }
    if let Some(up) = &a.up {
        let Some(body) = model.options.body.as_mut().filter(|b| b.frame.is_some()) else {
            return Err(usage(
                "--up is for a model fitted with --body-frame (its test demos are turned into the body frame by it)",
            ));
        };
        body.up = parse_up(up)?;
        body.validate().map_err(usage)?;
    }
    // A chain model's joints (and its body frame's) are the ones read.
    let ro = read_opts(a.fps, &a.gaps)?;
    let ro = if model.joints.is_empty() {
        ro
    } else {
        let mut joints = model.joints.clone();
        if let Some((j1, j2)) = model.options.body.as_ref().and_then(|b| b.frame.clone()) {
            for j in [j1, j2] {
                if !joints.contains(&j) {
                    joints.push(j);
                }
            }
        }
        ro.with_joints(&joints)
    };
    let (set, gaps) = read_demos(&a.demos, &ro)?;
    let table = match &a.constraints {
        Some(p) => Some(demos::read_constraints_csv(p).code(INPUT)?),
        None => None,
    };
    let truth = match truth_path(&a.demos, a.truth.as_ref()) {
        Some(p) => Some(read_demos(&p, &ro)?.0),
        None => None,
    };
    let r = eval::evaluate(&model, &set, table.as_ref(), truth.as_ref())
        .with_context(|| format!("evaluating on {}", a.demos.display()))
        .code(MODEL)?;
    print_report(&r, a.json, &gaps)
}

fn segment(a: &SegmentArgs) -> Result<()> {
    // The joints that matter: --by and --joints, when --joints is given.
    let ro = read_opts(a.fps, &a.gaps)?;
    let ro = match &a.joints {
        Some(j) => {
            let mut names: Vec<&str> = j.split(',').map(str::trim).collect();
            names.extend(a.by.as_deref());
            ro.with_joints(&names)
        }
        None => ro,
    };
    let (set, gaps) = read_demos(&a.demos, &ro)?;
    let (out, report) =
        demos::segment_at_speed_minima(&set, a.by.as_deref(), &SegmentOptions::default())
            .code(INPUT)?;
    let note = format!(
        "segmented from {} by mimic-learner segment{}",
        a.demos.display(),
        a.by.as_ref()
            .map(|b| format!(" --by {b}"))
            .unwrap_or_default()
    );
    let mut head: Vec<String> = label(&a.demos).0.into_iter().collect();
    head.push(note);
    let heads: Vec<&str> = head.iter().map(String::as_str).collect();
    match out {
        DemoSet::Points(p) => demos::write_points_csv(&a.out, &p, &heads).code(OUTPUT)?,
        DemoSet::Chains(c) => {
            let c = match &a.joints {
                Some(j) => {
                    let names: Vec<&str> = j.split(',').map(str::trim).collect();
                    c.iter()
                        .map(|d| d.select(&names))
                        .collect::<std::result::Result<Vec<_>, _>>()
                        .code(USAGE)?
                }
                None => c,
            };
            demos::write_chains_csv(&a.out, &c, &heads).code(OUTPUT)?;
        }
    }
    if a.json {
        let text = report.to_string();
        eprintln!("mimic-learner: {}", text.lines().next().unwrap_or_default());
        print_out(&format!("{}\n", with_gaps(&report, &gaps)?))?;
    } else {
        print_out(&report.to_string())?;
    }
    Ok(())
}

fn modes(a: &ModesArgs) -> Result<()> {
    let model = read_model(&a.model)?;
    let q = model.shape.pca.len();
    if a.modes == 0 || a.modes > 6 || a.modes > q {
        return Err(usage(format!(
            "--modes {} is not in 1..={} (the model has {q} components)",
            a.modes,
            q.min(6)
        )));
    }
    crate::modes::draw(&model, a.modes, &a.out).code(OUTPUT)?;
    eprintln!("mimic-learner: wrote {}", a.out.display());
    Ok(())
}
