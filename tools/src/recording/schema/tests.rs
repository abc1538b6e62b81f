use super::*;

fn round_trip_num(v: f64) -> f64 {
    let text = serde_json::to_string(&Num(v)).unwrap();
    serde_json::from_str::<Num>(&text).unwrap().0
}

#[test]
fn floats_survive_bit_exactly() {
    let cases = [
        0.0,
        -0.0,
        0.1 + 0.2,
        1.0 / 3.0,
        f64::MIN_POSITIVE,
        f64::MIN_POSITIVE / 3.0, // subnormal
        f64::from_bits(1),       // smallest subnormal
        -f64::from_bits(0x000f_ffff_ffff_ffff),
        f64::MAX,
        f64::MIN,
        f64::EPSILON,
        1e300,
        123_456_789.123_456_78,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
        -f64::NAN,
        f64::from_bits(0x7ff0_0000_0000_0001), // signalling NaN
    ];
    for v in cases {
        assert_eq!(round_trip_num(v).to_bits(), v.to_bits(), "{v:e}");
    }
}

#[test]
fn non_finite_floats_are_strings() {
    assert_eq!(serde_json::to_string(&Num(f64::NAN)).unwrap(), "\"NaN\"");
    assert_eq!(
        serde_json::to_string(&Num(f64::NEG_INFINITY)).unwrap(),
        "\"-Infinity\""
    );
    assert!(serde_json::from_str::<Num>("\"nan\"").is_err());
    assert!(serde_json::from_str::<Num>("\"NaN(0x0000000000000001)\"").is_err());
    assert_eq!(serde_json::from_str::<Num>("3").unwrap().0, 3.0);
}

/// Whether `value` has the shape `schema` describes: types, properties,
/// required keys, array items and lengths, minimums (what the derived
/// schemas use).
fn conforms(value: &Value, schema: &Value, at: &str) -> Result<(), String> {
    let types: Vec<&str> = match &schema["type"] {
        Value::String(t) => vec![t.as_str()],
        Value::Array(ts) => ts.iter().filter_map(Value::as_str).collect(),
        _ => vec![],
    };
    let kind = match value {
        Value::Null => "null",
        Value::Bool(_) => "boolean",
        Value::Number(n) if n.is_u64() || n.is_i64() => "integer",
        Value::Number(_) => "number",
        Value::String(_) => "string",
        Value::Array(_) => "array",
        Value::Object(_) => "object",
    };
    let fits = types.is_empty()
        || types.contains(&kind)
        || (kind == "integer" && types.contains(&"number"));
    if !fits {
        return Err(format!("{at}: {kind}, the schema says {types:?}"));
    }
    if let (Some(min), Some(v)) = (schema["minimum"].as_f64(), value.as_f64())
        && v < min
    {
        return Err(format!("{at}: {v} below the minimum {min}"));
    }
    if let Value::Object(map) = value {
        let properties = schema["properties"].as_object();
        for key in map.keys() {
            let sub = properties
                .and_then(|p| p.get(key))
                .ok_or_else(|| format!("{at}.{key}: not in the schema"))?;
            conforms(&map[key], sub, &format!("{at}.{key}"))?;
        }
        for key in schema["required"].as_array().into_iter().flatten() {
            let key = key.as_str().unwrap_or_default();
            if !map.contains_key(key) {
                return Err(format!("{at}.{key}: required but missing"));
            }
        }
    }
    if let Value::Array(items) = value {
        if let Some(n) = schema["minItems"].as_u64()
            && (items.len() as u64) < n
        {
            return Err(format!("{at}: {} items, at least {n}", items.len()));
        }
        if let Some(n) = schema["maxItems"].as_u64()
            && (items.len() as u64) > n
        {
            return Err(format!("{at}: {} items, at most {n}", items.len()));
        }
        for (i, item) in items.iter().enumerate() {
            conforms(item, &schema["items"], &format!("{at}[{i}]"))?;
        }
    }
    Ok(())
}

#[test]
fn every_message_conforms_to_its_derived_schema() {
    let mut state = StateSample::zeroed();
    state.joints[2] = f64::NAN;
    state.fault_joint = 3;
    let mut out = Vec::new();
    encode_state(&state, &mut out).unwrap();
    let mut messages = vec![(TOPIC_STATE, out)];
    let event = GoalEvent {
        header: Header::CURRENT,
        kind: GoalEventKind::Finished.code(),
        reason: 0,
        goal_id: 2,
        request_id: 1,
        cycle: 900,
        time_s: 0.9,
        joints: [0.1; NUM_JOINTS],
        ee: [0.6, 0.1, 0.3],
    };
    let mut out = Vec::new();
    encode_event(&event, &mut out).unwrap();
    messages.push((TOPIC_GOAL_EVENTS, out));
    let record = CommandRecord {
        header: Header::CURRENT,
        sequence: 4,
        request: CommandRequest::plane_move(1, 2.0, &[[0.6, 0.1], [0.7, 0.0]]).unwrap(),
        reply: CommandReply::accepted(1, 2, 100),
    };
    let mut out = Vec::new();
    encode_command(&record, &mut out).unwrap();
    messages.push((TOPIC_COMMANDS, out));
    let mut scene = SceneSample::empty();
    scene.count = 1;
    scene.obstacles[0] = Obstacle {
        id: 1,
        x: 0.6,
        y: 0.1,
        radius: 0.05,
        height: 0.3,
    };
    let mut out = Vec::new();
    encode_scene(&scene, &mut out).unwrap();
    messages.push((TOPIC_SCENE, out));
    for found in [true, false] {
        let marker = MarkerRecord {
            frame: 1,
            cycle: 40,
            time_s: 0.04,
            found,
            u: found.then_some(400.5),
            v: found.then_some(300.25),
            status: "found".into(),
            pixels: found.then_some(120),
            width: 800,
            height: 600,
            scene_revision: 1,
        };
        let mut out = Vec::new();
        encode_marker(&marker, &mut out).unwrap();
        messages.push((TOPIC_MARKERS, out));
    }
    let mut out = Vec::new();
    encode_image(b"png", 1_500_000_000, &mut out).unwrap();
    messages.push((TOPIC_CAMERA, out));
    for (topic, bytes) in messages {
        let value: Value = serde_json::from_slice(&bytes).unwrap();
        let schema = schema_json(topic).unwrap();
        conforms(&value, &schema, topic).unwrap();
    }
    // And the checker does catch a stray key and a wrong type.
    let schema = schema_json(TOPIC_GOAL_EVENTS).unwrap();
    let mut out = Vec::new();
    encode_event(&event, &mut out).unwrap();
    let mut value: Value = serde_json::from_slice(&out).unwrap();
    value["cycle"] = json!("soon");
    assert!(conforms(&value, &schema, "e").is_err());
    value["cycle"] = json!(1);
    value["extra"] = json!(1);
    assert!(conforms(&value, &schema, "e").is_err());
}

#[test]
fn derived_schemas_describe_every_property_and_keep_the_float_strings() {
    for topic in [
        TOPIC_STATE,
        TOPIC_GOAL_EVENTS,
        TOPIC_COMMANDS,
        TOPIC_SCENE,
        TOPIC_MARKERS,
    ] {
        let schema = schema_json(topic).unwrap();
        assert_eq!(
            schema["$schema"],
            "https://json-schema.org/draft/2020-12/schema"
        );
        assert!(schema["description"].is_string(), "{topic}");
        for (key, property) in schema["properties"].as_object().unwrap() {
            assert!(
                property["description"].is_string(),
                "{topic}: {key} has no description"
            );
        }
    }
    let state = schema_json(TOPIC_STATE).unwrap();
    assert_eq!(
        state["properties"]["time_s"]["type"],
        json!(["number", "string"])
    );
    assert_eq!(state["properties"]["joints"]["maxItems"], 6);
    assert!(state["$defs"].is_null(), "every subschema is inline");
}

#[test]
fn every_channel_has_a_schema() {
    for c in CHANNELS {
        let s = schema_json(c.topic).unwrap();
        assert_eq!(s["title"], c.schema_name);
        assert_eq!(s["type"], "object");
    }
    assert!(schema_json("/other").is_none());
}

#[test]
fn names_are_written_for_people() {
    let mut s = StateSample::zeroed();
    s.mode = Mode::Moving.code();
    s.backend = 77;
    let mut out = Vec::new();
    encode_state(&s, &mut out).unwrap();
    let v: Value = serde_json::from_slice(&out).unwrap();
    assert_eq!(v["mode"], "moving");
    assert_eq!(v["mode_code"], 1);
    assert_eq!(v["fault"], "none");
    assert_eq!(v["backend"], "unknown(77)");
    assert_eq!(v["fault_joint"], Value::Null);
}

#[test]
fn a_link_round_trips_and_its_state_is_named() {
    use mimic_shm_types::udp::{ArmFault, STATUS_ENABLED, STATUS_PROTECTIVE_STOP};
    let mut s = StateSample::zeroed();
    s.backend = BackendCode::Udp.code();
    s.cycle = 1234;
    s.link = LinkSample {
        received: u64::MAX,
        lost: 2,
        late: 3,
        corrupt: 4,
        duplicated: 5,
        out_of_order: 6,
        refused: 7,
        send_errors: 8,
        state: LinkState::Down.code(),
        session: u32::MAX,
        arm_status: STATUS_ENABLED | STATUS_PROTECTIVE_STOP,
        arm_fault: ArmFault::Watchdog.code(),
        arm_missed_replies: 11,
        echo_lag: 12,
    };
    let mut out = Vec::new();
    encode_state(&s, &mut out).unwrap();
    let v: Value = serde_json::from_slice(&out).unwrap();
    assert_eq!(v["link"]["state"], "down");
    assert_eq!(v["link"]["state_code"], 2);
    assert_eq!(v["link"]["received"], u64::MAX);
    assert_eq!(decode_state(&out).unwrap(), s);
    // Every key the schema requires is written.
    let schema = schema_json(TOPIC_STATE).unwrap();
    for key in schema["properties"]["link"]["required"].as_array().unwrap() {
        let key = key.as_str().unwrap();
        assert!(v["link"].get(key).is_some(), "missing link.{key}");
    }
    for key in schema["required"].as_array().unwrap() {
        let key = key.as_str().unwrap();
        assert!(v.get(key).is_some(), "missing {key}");
    }
}

#[test]
fn a_state_without_a_link_reads_as_no_link() {
    let mut out = Vec::new();
    encode_state(&StateSample::zeroed(), &mut out).unwrap();
    let mut v: Value = serde_json::from_slice(&out).unwrap();
    assert_eq!(v["link"]["state"], "none");
    // A recording of contract version 2 has no link object.
    v.as_object_mut().unwrap().remove("link");
    let old = serde_json::to_vec(&v).unwrap();
    assert_eq!(decode_state(&old).unwrap().link, LinkSample::NONE);
}

#[test]
fn only_stored_goal_rows_are_written() {
    let req = CommandRequest::plane_move(1, 2.0, &[[0.6, 0.1], [0.7, 0.0]]).unwrap();
    assert_eq!(stored_rows(&req.goal), 2);
    let mut odd = req;
    odd.goal.points[9][3] = 1.0; // a peer's stray value beyond count
    assert_eq!(stored_rows(&odd.goal), 10);
    odd.goal.count = 1000;
    assert_eq!(stored_rows(&odd.goal), MAX_WAYPOINTS);
}
