use super::*;

fn points(text: &str, fps: Option<f64>) -> Result<Vec<PointDemo>, DemoError> {
    read_points(
        text.as_bytes(),
        "p.csv",
        &ReadOptions {
            fps,
            ..ReadOptions::default()
        },
    )
}

fn chains(text: &str, fps: Option<f64>) -> Result<Vec<ChainDemo>, DemoError> {
    read_chains(
        text.as_bytes(),
        "c.csv",
        &ReadOptions {
            fps,
            ..ReadOptions::default()
        },
    )
}

fn err(r: Result<impl std::fmt::Debug, DemoError>) -> String {
    r.unwrap_err().to_string()
}

#[test]
fn reads_points_2d_and_3d() {
    let d = points(
        "# a comment\ndemo,t,x,y\na,0,1,2\n\na,0.5,3,4\nb,0,5,6\n",
        None,
    )
    .unwrap();
    assert_eq!(d.len(), 2);
    assert_eq!((d[0].id.as_str(), d[0].dim, d[0].len()), ("a", 2, 2));
    assert_eq!(d[0].points[1], Vector3::new(3.0, 4.0, 0.0));
    assert_eq!(d[1].t, [0.0]);
    // Columns in any order, with spaces and quotes.
    let d = points("x, y ,z,t,demo\n1,2,3,0.25,\"q,1\"\n", None).unwrap();
    assert_eq!((d[0].id.as_str(), d[0].dim), ("q,1", 3));
    assert_eq!(
        (d[0].t[0], d[0].points[0]),
        (0.25, Vector3::new(1.0, 2.0, 3.0))
    );
}

#[test]
fn nan_times_need_a_frame_rate() {
    let text = "demo,t,x,y\na,NaN,1,2\na,NaN,3,4\na,,5,6\n";
    assert_eq!(
        err(points(text, None)),
        "p.csv:2:2 (column `t`): demo `a` has no times (t is NaN) and no frame rate was given; \
         pass a frame rate (e.g. --fps 30)"
    );
    let d = points(text, Some(4.0)).unwrap();
    assert_eq!(d[0].t, [0.0, 0.25, 0.5]);
    assert_eq!(
        err(points(text, Some(0.0))),
        "frame rate 0 is not a finite positive number of frames per second"
    );
    assert_eq!(
        err(points("demo,t,x,y\na,0,1,2\na,NaN,3,4\n", None)),
        "p.csv:3:2 (column `t`): demo `a` mixes times and NaN (its first row has a time)"
    );
}

#[test]
fn reads_the_real_data_layout() {
    // The header of data/human-arm/human1.csv: `clip` for `demo`, a `frame`
    // column, NaN times. Frame numbers give the times.
    let text = "clip,frame,t,joint,x,y,z\n\
                A,0,NaN,s,0,0,0\nA,0,NaN,w,1,0,0\n\
                A,2,NaN,w,1,1,0\nA,2,NaN,s,0,0,0\n\
                B,0,NaN,s,0,0,1\nB,0,NaN,w,0,1,1\n";
    let d = chains(text, Some(30.0)).unwrap();
    assert_eq!(d.len(), 2);
    assert_eq!(d[0].joints, ["s", "w"]);
    assert_eq!(d[0].t, [0.0, 2.0 / 30.0]);
    // Joint rows are put in the first frame's order.
    assert_eq!(
        d[0].frames[1],
        [Vector3::zeros(), Vector3::new(1.0, 1.0, 0.0)]
    );
    assert_eq!(d[1].frames[0][1], Vector3::new(0.0, 1.0, 1.0));
    assert!(err(chains(text, None)).starts_with("c.csv:2:3 (column `t`): demo `A` has no times"));
}

#[test]
fn chain_frames_without_frame_column() {
    // Keyed by t.
    let d = chains(
        "demo,t,joint,x,y,z\na,0,s,0,0,0\na,0,w,1,0,0\na,1,s,0,0,0\na,1,w,2,0,0\n",
        None,
    )
    .unwrap();
    assert_eq!(d[0].len(), 2);
    // Neither frame nor time: a frame ends when a joint repeats.
    let d = chains(
        "demo,t,joint,x,y,z\na,NaN,s,0,0,0\na,NaN,w,1,0,0\na,NaN,s,0,0,0\na,NaN,w,2,0,0\n",
        Some(10.0),
    )
    .unwrap();
    assert_eq!((d[0].len(), d[0].t[1]), (2, 0.1));
    assert_eq!(d[0].frames[1][1].x, 2.0);
}

#[test]
fn errors_name_file_line_and_column() {
    let cases: &[(&str, &str)] = &[
        (
            "demo,t,x,y\na,0,1,abc\n",
            "p.csv:2:4 (column `y`): `abc` is not a number",
        ),
        (
            "demo,t,x,y\na,0,1,inf\n",
            "p.csv:2:4 (column `y`): inf is not a finite number",
        ),
        (
            "demo,t,x,y\na,0,NaN,1\n",
            "p.csv:2: demo `a`: the point is missing (nan) in every frame (1 frame); check the \
             tracker's output, or leave the demo out of the file",
        ),
        (
            "demo,t,x,y\na,inf,1,1\n",
            "p.csv:2:2 (column `t`): inf is not a finite number",
        ),
        ("demo,t,x,y\na,0,1\n", "p.csv:2: 3 fields, the header has 4"),
        (
            "demo,t,x,q\n",
            "p.csv:1:4 (column `q`): unknown column (expected `demo,t,x,y[,z]`)",
        ),
        (
            "demo,t,x,x\n",
            "p.csv:1:4 (column `x`): repeated column, first at column 3",
        ),
        (
            "clip,t,demo,x,y\n",
            "p.csv:1:3 (column `demo`): repeated column, first at column 1",
        ),
        (
            "demo,x,y\n",
            "p.csv:1: the header has no `t` column (expected `demo,t,x,y[,z]`)",
        ),
        (
            "",
            "p.csv: empty file, expected a header line such as `demo,t,x,y[,z]`",
        ),
        (
            "# only\ndemo,t,x,y\n",
            "p.csv: no data rows after the header",
        ),
        (
            "demo,t,x,y\na,1,0,0\na,1,0,0\n",
            "p.csv:3:2 (column `t`): demo `a`: 1 does not increase on the previous frame's 1",
        ),
        (
            "demo,t,x,y\na,0,0,0\nb,0,0,0\na,1,0,0\n",
            "p.csv:4:1 (column `demo`): demo `a` started at line 2 and reappears after other demos",
        ),
        (
            "demo,t,x,y\n\"a,0,0,0\n",
            "p.csv:2:1 (column `demo`): malformed quoted field",
        ),
        (
            "demo,t,x,y\n\"a\"b,0,0,0\n",
            "p.csv:2:1 (column `demo`): malformed quoted field",
        ),
        (
            "demo,t,x,y\n,0,0,0\n",
            "p.csv:2:1 (column `demo`): empty field",
        ),
        (
            "demo,frame,t,x,y\na,3,NaN,0,0\na,-1,NaN,0,0\n",
            "p.csv:3:2 (column `frame`): `-1` is not a frame number (a non-negative integer)",
        ),
        (
            "demo,frame,t,x,y\na,3,NaN,0,0\na,2,NaN,0,0\n",
            "p.csv:3:2 (column `frame`): demo `a`: 2 does not increase on the previous frame's 3",
        ),
    ];
    for (text, want) in cases {
        assert_eq!(&err(points(text, Some(30.0))), want, "input {text:?}");
    }
    let chain_cases: &[(&str, &str)] = &[
        (
            "demo,t,x,y,z\n",
            "c.csv:1: the header has no `joint` column (expected `demo,t,joint,x,y,z`)",
        ),
        (
            "demo,t,joint,x,y\n",
            "c.csv:1: the header has no `z` column (expected `demo,t,joint,x,y,z`)",
        ),
        (
            "demo,t,joint,x,y,z\na,0,s,0,0,0\na,0,s,1,0,0\n",
            "c.csv:3:3 (column `joint`): demo `a`: joint `s` appears twice in the frame starting at line 2",
        ),
        (
            "demo,t,joint,x,y,z\na,0,s,0,0,0\na,0,w,1,0,0\na,1,s,0,0,0\na,2,s,0,0,0\na,2,w,0,0,0\n",
            "c.csv:4:3 (column `joint`): demo `a`: the frame starting here has no `w` row",
        ),
        (
            "demo,t,joint,x,y,z\na,0,s,0,0,0\na,1,s,0,0,0\na,1,e,1,0,0\n",
            "c.csv:4:3 (column `joint`): demo `a`: joint `e` is not in the demo's first frame (s)",
        ),
        (
            "demo,t,joint,x,y,z\na,0,,0,0,0\n",
            "c.csv:2:3 (column `joint`): empty field",
        ),
    ];
    for (text, want) in chain_cases {
        assert_eq!(&err(chains(text, None)), want, "input {text:?}");
    }
    let missing = read_points_csv(Path::new("/nonexistent/demos.csv"), &ReadOptions::default());
    assert!(err(missing).starts_with("/nonexistent/demos.csv: "));
}

#[test]
fn constraints_read_and_errors() {
    let t = read_constraints("demo,p,size\na,0.5,3\nb,0.25,4\n".as_bytes(), "k.csv").unwrap();
    assert_eq!(t.names, ["p", "size"]);
    assert_eq!(t.get("b"), Some(&[0.25, 4.0][..]));
    assert_eq!(t.column("size"), Some(1));
    assert_eq!(
        t.for_demos(&["b", "a"]).unwrap(),
        [vec![0.25, 4.0], vec![0.5, 3.0]]
    );
    assert_eq!(
        err(t.for_demos(&["c"])),
        "no constraints for demo `c` in k.csv"
    );
    let cases: &[(&str, &str)] = &[
        (
            "demo\n",
            "k.csv:1: a constraints header needs at least one constraint column after `demo`",
        ),
        (
            "p,demo\n",
            "k.csv:1: the header has no `demo` column (expected `demo,<name>,<name>...`)",
        ),
        (
            "demo,p,p\n",
            "k.csv:1:3 (column `p`): repeated column, first at column 2",
        ),
        (
            "demo,p\na,1\na,2\n",
            "k.csv:3:1 (column `demo`): demo `a` already has a row at line 2",
        ),
        (
            "demo,p\na,NaN\n",
            "k.csv:2:2 (column `p`): NaN is not a finite number",
        ),
        (
            "demo,p\na,x\n",
            "k.csv:2:2 (column `p`): `x` is not a number",
        ),
        ("demo,p\n", "k.csv: no data rows after the header"),
    ];
    for (text, want) in cases {
        assert_eq!(
            &err(read_constraints(text.as_bytes(), "k.csv")),
            want,
            "input {text:?}"
        );
    }
}

#[test]
fn write_read_round_trip_is_bit_exact() {
    let p = vec![PointDemo {
        id: "#odd, \"id\"".into(),
        dim: 3,
        t: vec![0.0, 0.1, 1.0 / 3.0],
        points: vec![
            Vector3::new(0.1, -2e-9, 1e300),
            Vector3::new(std::f64::consts::PI, 0.0, -0.0),
            Vector3::new(1.0 / 7.0, 5.0, 6.0),
        ],
    }];
    let mut buf = Vec::new();
    write_points(&mut buf, "mem", &p, &["synthetic\nsecond line"]).unwrap();
    let text = String::from_utf8(buf.clone()).unwrap();
    assert!(text.starts_with("# synthetic\n# second line\ndemo,t,x,y,z\n\"#odd, \"\"id\"\"\","));
    assert_eq!(
        read_points(&buf[..], "mem", &ReadOptions::default()).unwrap(),
        p
    );

    let c = vec![ChainDemo {
        id: "c#1".into(),
        joints: vec!["s".into(), "w".into()],
        t: vec![0.5, 0.75],
        frames: vec![
            vec![Vector3::new(0.1, 0.2, 0.3), Vector3::new(0.4, 0.5, 0.6)],
            vec![Vector3::new(0.7, 0.8, 0.9), Vector3::new(1.0, 1.1, 1.2)],
        ],
    }];
    let mut buf = Vec::new();
    write_chains(&mut buf, "mem", &c, &[]).unwrap();
    assert_eq!(
        read_chains(&buf[..], "mem", &ReadOptions::default()).unwrap(),
        c
    );
    match read_demos(&buf[..], "mem", &ReadOptions::default()).unwrap() {
        DemoSet::Chains(d) => assert_eq!(d, c),
        DemoSet::Points(_) => panic!("read as points"),
    }

    let k = ConstraintTable {
        names: vec!["p".into()],
        ids: vec!["c#1".into()],
        values: vec![vec![0.123456789012345]],
        source: "mem".into(),
    };
    let mut buf = Vec::new();
    write_constraints(&mut buf, "mem", &k, &["x"]).unwrap();
    assert_eq!(read_constraints(&buf[..], "mem").unwrap(), k);
}

#[test]
fn writers_refuse_bad_demos() {
    let a = PointDemo {
        id: "a".into(),
        dim: 2,
        t: vec![0.0],
        points: vec![Vector3::zeros()],
    };
    let b = PointDemo {
        id: "b".into(),
        dim: 3,
        ..a.clone()
    };
    assert_eq!(
        err(write_points(Vec::new(), "mem", &[a, b], &[])),
        "demo `b`: is 3D in a file of 2D demos"
    );
}

#[test]
fn image_axes_read_u_v_and_name_them_in_errors() {
    let image = ReadOptions {
        axes: Axes::Image,
        ..ReadOptions::default()
    };
    let d = read_points("demo,t,v,u\na,0,2,1\na,1,4,3\n".as_bytes(), "i.csv", &image).unwrap();
    assert_eq!((d[0].dim, d[0].points[1]), (2, Vector3::new(3.0, 4.0, 0.0)));
    let e = |text: &str| err(read_points(text.as_bytes(), "i.csv", &image));
    assert_eq!(
        e("demo,t,u,v\na,0,1,oops\n"),
        "i.csv:2:4 (column `v`): `oops` is not a number"
    );
    assert!(
        e("demo,t,u\na,0,1\n").contains("`v`"),
        "{}",
        e("demo,t,u\na,0,1\n")
    );
    assert!(e("demo,t,u\na,0,1\n").contains("demo,t,u,v"));
    // Image axes know no x, y or z; table axes know no u, v.
    assert!(
        e("demo,t,x,y\na,0,1,2\n").contains("unknown column"),
        "{}",
        e("demo,t,x,y\na,0,1,2\n")
    );
    assert!(e("demo,t,u,v,z\na,0,1,2,3\n").contains("unknown column"));
    assert!(err(points("demo,t,u,v\na,0,1,2\n", None)).contains("unknown column"));
}
