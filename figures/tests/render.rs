//! Each figure drawn from a small synthetic sweep: valid SVG with the expected groups, labels
//! and colours; nothing to draw is `NoData`; a running sweep says so.

use figures::{curriculum_colour_hex, render, EpisodeBand, Figure, FigureData, FigureError, TrialPoint, TrialSwitches};

const CURRICULA: [&str; 5] = ["C1", "C2", "C3", "C4", "C5"];
const TACTILE: [&str; 2] = ["none", "3d"];

fn point(trial_id: i64, curriculum: &str, tactile: &str, seed: u64, episode: u32) -> TrialPoint {
    let c = CURRICULA.iter().position(|x| *x == curriculum).unwrap() as f64;
    let t = episode as f64 / 2000.0;
    TrialPoint {
        trial_id,
        variant: String::new(),
        curriculum: curriculum.into(),
        tactile: tactile.into(),
        object: "O1".into(),
        seed,
        lr_schedule: "piecewise".into(),
        episode,
        cumulative_reward: -300.0 + 250.0 * t + 10.0 * c + seed as f64,
        mean_lift_mm: 5.0 + 20.0 * t + c + seed as f64 * 0.5,
        lift_success_pct: 80.0 * t * (1.0 + c) / 5.0 + seed as f64,
        // Some negatives, which figures clip to 0.
        rotations: 3.0 * t * (4.0 - c) - 0.5 + seed as f64 * 0.1,
        grasp_pct: Some((60.0 * t * (1.0 + c) / 5.0 + 5.0 * seed as f64).min(100.0)),
        desired_lift_mm: 25.0,
    }
}

fn sweep(complete: bool) -> FigureData {
    let mut checkpoints = Vec::new();
    let mut finals = Vec::new();
    let mut id = 0;
    for c in CURRICULA {
        for t in TACTILE {
            for seed in 0..4 {
                id += 1;
                for episode in (250..=2000).step_by(250) {
                    checkpoints.push(point(id, c, t, seed, episode));
                }
                finals.push(point(id, c, t, seed, 2000));
            }
        }
    }
    FigureData {
        sweep_name: "synthetic".into(),
        complete,
        episodes_total: 2000,
        switch_after_episodes: vec![1000],
        trial_switches: Vec::new(),
        checkpoints,
        finals,
        lift_bands: Vec::new(),
    }
}

fn scheduler_sweep() -> FigureData {
    let mut data = sweep(true);
    for (k, schedule) in ["constant", "linear", "piecewise"].into_iter().enumerate() {
        for episode in 1..=2000u32 {
            // Piecewise reaches the 21–29 mm band soonest after the switch.
            let after = episode.saturating_sub(1000) as f64;
            let lift = if episode <= 1000 { 10.0 } else { 10.0 + (after / (20.0 * (3 - k) as f64)).min(15.0) };
            data.lift_bands.push(EpisodeBand {
                curriculum: "C5".into(),
                tactile: "none".into(),
                object: "O1".into(),
                lr_schedule: schedule.into(),
                episode,
                count: 4,
                mean_lift_mm: lift,
                sd_lift_mm: 2.0,
                desired_lift_mm: 25.0,
            });
        }
    }
    data
}

fn assert_svg(svg: &str, figure: &str) {
    assert!(svg.starts_with("<svg class=\"wadd-figure\""), "root: {}", &svg[..80.min(svg.len())]);
    assert!(svg.contains(&format!("data-figure=\"{figure}\"")));
    assert!(svg.trim_end().ends_with("</svg>"));
    assert!(!svg.contains("@@wadd"), "a group placeholder was left in the SVG");
    assert_eq!(svg.matches("<g").count(), svg.matches("</g>").count(), "unbalanced groups");
    assert_eq!(svg.matches("<text").count(), svg.matches("</text>").count());
}

#[test]
fn waddington_has_one_path_per_curriculum_in_each_tactile_panel() {
    let svg = render(Figure::Waddington, &sweep(true)).unwrap();
    assert_svg(&svg, "waddington");
    assert_eq!(svg.matches("class=\"waddington-panel\"").count(), 2);
    assert_eq!(svg.matches("class=\"curriculum-path\"").count(), 10);
    for c in CURRICULA {
        for t in TACTILE {
            assert!(svg.contains(&format!("id=\"path-O1-piecewise-{t}-{c}\"")), "missing path {c} {t}");
        }
    }
    assert!(svg.contains("data-episodes=\"250,500,750,1000,1250,1500,1750,2000\""));
    for label in ["C1 [L | L+R]", "C2 [R | L+R]", "C3 [L+R | L+R]", "C4 [L+R | R]", "C5 [L+R | L]", "No-tactile", "3D-force"] {
        assert!(svg.contains(label), "missing label {label}");
    }
    assert!(svg.contains("completed rotations per episode (turns)") && svg.contains("lift success (% of steps in band)"));
    assert!(!svg.contains("data so far"));
}

#[test]
fn waddington_means_clip_negative_rotations_to_zero() {
    let data = sweep(true);
    let paths = figures::waddington_paths(&data.checkpoints);
    let c5 = paths.iter().find(|p| p.curriculum == "C5" && p.tactile == "none").unwrap();
    // C5's synthetic rotations are −0.5 + 0.1·seed < 0 at every episode.
    assert!(c5.points.iter().all(|p| p.rotations == 0.0));
    let c1 = paths.iter().find(|p| p.curriculum == "C1" && p.tactile == "none").unwrap();
    assert_eq!(c1.points.len(), 8);
    assert!(c1.points.iter().all(|p| p.count == 4));
    let last = c1.points.last().unwrap();
    // Mean of 3·4 − 0.5 + 0.1·seed over seeds 0–3 = 11.65.
    assert!((last.rotations - 11.65).abs() < 1e-9);
}

#[test]
fn each_lr_schedule_gets_its_own_row_of_panels_and_paths() {
    let mut data = sweep(true);
    let constant: Vec<TrialPoint> =
        data.checkpoints.iter().map(|p| TrialPoint { lr_schedule: "constant".into(), trial_id: p.trial_id + 1000, ..p.clone() }).collect();
    data.checkpoints.extend(constant);
    let finals: Vec<TrialPoint> =
        data.finals.iter().map(|p| TrialPoint { lr_schedule: "constant".into(), trial_id: p.trial_id + 1000, ..p.clone() }).collect();
    data.finals.extend(finals);

    let paths = figures::waddington_paths(&data.checkpoints);
    assert_eq!(paths.len(), 20);
    assert!(paths.iter().all(|p| p.points.iter().all(|q| q.count == 4)), "schedules were mixed in one path");
    let svg = render(Figure::Waddington, &data).unwrap();
    assert_eq!(svg.matches("class=\"waddington-panel\"").count(), 4);
    assert!(svg.contains("id=\"path-O1-constant-3d-C2\"") && svg.contains("No-tactile · constant LR"));
    let joint = render(Figure::Joint, &data).unwrap();
    assert_eq!(joint.matches("class=\"joint-panel\"").count(), 20);
    let boxes = render(Figure::RewardBoxplots, &data).unwrap();
    assert_eq!(boxes.matches("class=\"boxplot-panel\"").count(), 4);
    let violins = render(Figure::Violins, &data).unwrap();
    assert_eq!(violins.matches("class=\"violin-panel\"").count(), 4);
    assert_eq!(violins.matches("data-trials=\"4\"").count(), 40);
}

#[test]
fn running_sweep_figures_say_data_so_far() {
    let data = sweep(false);
    for figure in [Figure::Waddington, Figure::Joint, Figure::RewardBoxplots, Figure::Violins, Figure::Hold] {
        let svg = render(figure, &data).unwrap();
        assert!(svg.contains("data so far (running)"), "{figure:?}");
        assert!(svg.contains("data-complete=\"false\""));
    }
}

#[test]
fn every_figure_without_data_is_no_data() {
    let empty = FigureData { sweep_name: "empty".into(), ..FigureData::default() };
    for figure in Figure::ALL {
        assert!(matches!(render(figure, &empty), Err(FigureError::NoData)), "{figure:?}");
    }
    // A sweep with results but one LR schedule has no lift bands: no scheduler figure.
    assert!(matches!(render(Figure::Scheduler, &sweep(true)), Err(FigureError::NoData)));
}

#[test]
fn joint_has_a_panel_per_curriculum_and_tactile_with_the_desired_band() {
    let svg = render(Figure::Joint, &sweep(true)).unwrap();
    assert_svg(&svg, "joint");
    assert_eq!(svg.matches("class=\"joint-panel\"").count(), 10);
    assert!(svg.contains("data-trials=\"4\""));
    assert!(svg.contains("desired lift ± 4 mm") && svg.contains("mean lift (mm)") && svg.contains("cumulative reward"));
    assert!(svg.contains("class=\"colour-bar\""));
}

#[test]
fn reward_boxplots_have_a_box_group_per_curriculum_per_panel() {
    let svg = render(Figure::RewardBoxplots, &sweep(true)).unwrap();
    assert_svg(&svg, "reward-boxplots");
    assert_eq!(svg.matches("class=\"boxplot-panel\"").count(), 2);
    assert_eq!(svg.matches("class=\"curriculum-boxes\"").count(), 10);
    assert!(svg.contains("cumulative reward (sum over the episode)") && svg.contains(">\nepisode\n<"));
}

#[test]
fn boxplot_whiskers_stop_at_the_last_value_within_one_and_a_half_iqr() {
    let b = figures::BoxStats::of(&[1.0, 2.0, 3.0, 4.0, 5.0, 100.0]).unwrap();
    assert_eq!((b.q1, b.median, b.q3), (2.25, 3.5, 4.75));
    assert_eq!(b.high_whisker, 5.0);
    assert_eq!(b.low_whisker, 1.0);
    assert_eq!(b.outliers, vec![100.0]);
}

#[test]
fn violins_show_lift_distance_and_rotations_per_object() {
    let svg = render(Figure::Violins, &sweep(true)).unwrap();
    assert_svg(&svg, "violins");
    assert_eq!(svg.matches("class=\"violin-panel\"").count(), 2);
    assert_eq!(svg.matches("class=\"violin\"").count(), 20);
    assert!(svg.contains("lift − desired lift (mm)") && svg.contains("completed rotations (turns)"));
}

#[test]
fn violin_density_integrates_to_about_one() {
    let d = figures::violin_density(&[1.0, 2.0, 2.5, 3.0, 7.0]);
    let area: f64 = d.windows(2).map(|w| (w[1].0 - w[0].0) * (w[0].1 + w[1].1) / 2.0).sum();
    // Cut one bandwidth past the data, so a little of the tails is missing.
    assert!(area > 0.8 && area <= 1.0, "area {area}");
    assert_eq!(figures::violin_density(&[4.0, 4.0]), vec![(4.0, 1.0)]);
}

#[test]
fn scheduler_draws_a_line_per_schedule_and_the_episodes_to_reach_the_band() {
    let data = scheduler_sweep();
    let svg = render(Figure::Scheduler, &data).unwrap();
    assert_svg(&svg, "scheduler");
    assert_eq!(svg.matches("class=\"schedule-line\"").count(), 3);
    // piecewise: lift = 10 + k/20 enters 21 mm at k = 220.
    assert!(svg.contains("piecewise linear (curriculum-based): in band 220 episodes after the switch"), "{svg}");
    assert!(svg.contains("constant: in band 660 episodes after the switch"));
    let piecewise: Vec<_> = data.lift_bands.iter().filter(|b| b.lr_schedule == "piecewise").cloned().collect();
    assert_eq!(figures::episodes_to_band_after_switch(&piecewise, 1000), Some(220));
    assert_eq!(figures::episodes_to_band_after_switch(&piecewise[..1100], 1000), None);
}

#[test]
fn a_curriculum_has_one_colour_in_every_figure() {
    let data = scheduler_sweep();
    let c2 = curriculum_colour_hex("C2").to_ascii_uppercase();
    assert_eq!(c2, "#FF7F0E");
    for figure in [Figure::Waddington, Figure::RewardBoxplots, Figure::Violins, Figure::Hold] {
        let svg = render(figure, &data).unwrap();
        // plotters writes colours as upper-case hex.
        assert!(svg.contains(&format!("stroke=\"{c2}\"")) || svg.contains(&format!("fill=\"{c2}\"")), "{figure:?}");
    }
    let colours: std::collections::HashSet<_> = CURRICULA.iter().map(|c| curriculum_colour_hex(c)).collect();
    assert_eq!(colours.len(), 5);
    assert_eq!(curriculum_colour_hex("my-own"), curriculum_colour_hex("my-own"));
    assert_eq!(figures::curriculum_label("C4"), "C4 [L+R | R]");
    assert_eq!(figures::curriculum_label("mine"), "mine");
}

#[test]
fn figure_names_round_trip_through_urls() {
    for f in Figure::ALL {
        assert_eq!(Figure::parse(&format!("{}.svg", f.name())), Some(f));
    }
    assert_eq!(Figure::parse("nope.svg"), None);
}

#[test]
fn waddington_episode_labels_do_not_pile_up_where_paths_coincide() {
    // Early learning: every curriculum still at (0 turns, 0 %), so all markers coincide.
    let mut data = sweep(false);
    for p in &mut data.checkpoints {
        p.rotations = -0.1;
        p.lift_success_pct = 0.0;
    }
    let svg = render(Figure::Waddington, &data).unwrap();
    let labels = svg.split("class=\"episode-labels\"").skip(1).map(|g| g.split("</g>").next().unwrap().matches("<text").count());
    for n in labels {
        assert!((1..=2).contains(&n), "{n} episode labels on one spot");
    }
    // Every path is still drawn, with all its markers.
    assert_eq!(svg.matches("class=\"curriculum-path\"").count(), 10);
}

#[test]
fn waddington_marks_each_adaptive_trials_own_switch_on_its_cells_path() {
    let mut data = sweep(true);
    // No shared switch; two No-tactile C1 trials switched after episodes 420 and 610, one 3D-force
    // C1 trial after 1,000 (at its longest).
    data.switch_after_episodes.clear();
    let switched = |trial_id, tactile: &str, at| TrialSwitches {
        trial_id,
        variant: String::new(),
        curriculum: "C1".into(),
        tactile: tactile.into(),
        object: "O1".into(),
        seed: 1,
        lr_schedule: "piecewise".into(),
        switch_episodes: vec![at],
    };
    data.trial_switches = vec![switched(1, "none", 420), switched(2, "none", 610), switched(3, "3d", 1000)];
    let svg = render(Figure::Waddington, &data).unwrap();
    let marks = |id: &str| {
        let at = svg.find(&format!("id=\"{id}\"")).unwrap_or_else(|| panic!("no {id}"));
        let rest = &svg[at..];
        let from = rest.find("data-switch-marks=\"").unwrap() + "data-switch-marks=\"".len();
        rest[from..from + rest[from..].find('"').unwrap()].to_string()
    };
    assert_eq!(marks("path-O1-piecewise-none-C1"), "250,500", "the checkpoints at or before 420 and 610");
    assert_eq!(marks("path-O1-piecewise-3d-C1"), "1000");
    assert_eq!(marks("path-O1-piecewise-none-C2"), "", "C2 has no switch here");
    assert!(svg.contains("curriculum switch"));
}

/// The attributes of the first `<g>` whose opening tag contains `marker`.
fn group_attrs(svg: &str, marker: &str) -> Option<std::collections::BTreeMap<String, String>> {
    let at = svg.find(marker)?;
    let start = svg[..at].rfind("<g ")?;
    let tag = &svg[start + 3..at + svg[at..].find('>')?];
    let mut attrs = std::collections::BTreeMap::new();
    for part in tag.split("\" ") {
        let (k, v) = part.split_once("=\"")?;
        attrs.insert(k.trim().to_string(), v.trim_end_matches('"').to_string());
    }
    Some(attrs)
}

#[test]
fn hold_has_a_dot_per_trial_at_its_final_grasp_and_lift_success_in_each_tactile_panel() {
    let data = sweep(true);
    let svg = render(Figure::Hold, &data).unwrap();
    assert_svg(&svg, "hold");
    assert_eq!(svg.matches("class=\"hold-panel\"").count(), 2);
    assert_eq!(svg.matches("data-trials=\"20\" data-left-out=\"0\"").count(), 2, "20 trials in each tactile panel");
    assert_eq!(svg.matches("class=\"trial-dot\"").count(), 40);
    for p in &data.finals {
        let dot = group_attrs(&svg, &format!("class=\"trial-dot\" data-trial=\"{}\"", p.trial_id)).unwrap_or_else(|| panic!("no dot for {p:?}"));
        assert_eq!(dot["data-curriculum"], p.curriculum);
        assert_eq!(dot["data-tactile"], p.tactile);
        assert_eq!(dot["data-colour"], curriculum_colour_hex(&p.curriculum));
        assert_eq!(dot["data-grasp-pct"].parse::<f64>().unwrap(), p.grasp_pct.unwrap());
        assert_eq!(dot["data-lift-success-pct"].parse::<f64>().unwrap(), p.lift_success_pct);
    }
    // Each dot sits inside the panel of its tactile mode.
    let none_panel = svg.split("class=\"hold-panel\"").nth(1).unwrap();
    assert!(none_panel.contains("data-tactile=\"none\""));
    assert_eq!(none_panel.split("class=\"hold-panel\"").next().unwrap().matches("class=\"trial-dot\"").count(), 20);
    assert_eq!(svg.matches("data-guide=\"grasp\" data-at=\"50\"").count(), 2);
    assert_eq!(svg.matches("data-guide=\"hold\" data-at=\"85\"").count(), 2);
    for text in ["grasp (% of steps in band, ≥ 2 fingers on the ball)", "lift success (% of steps in band)", "C1 [L | L+R]", "No-tactile", "3D-force"]
    {
        assert!(svg.contains(text), "missing {text}");
    }
    assert!(!svg.contains("class=\"left-out\"") && !svg.contains("data so far"));
}

#[test]
fn hold_leaves_out_trials_without_a_measured_grasp_and_says_how_many() {
    let mut data = sweep(false);
    // Seed 0's trials came from an older worker: no grasp measured.
    for p in data.finals.iter_mut().filter(|p| p.seed == 0) {
        p.grasp_pct = None;
    }
    let svg = render(Figure::Hold, &data).unwrap();
    assert_svg(&svg, "hold");
    assert_eq!(svg.matches("class=\"trial-dot\"").count(), 30);
    for p in &data.finals {
        let drawn = svg.contains(&format!("class=\"trial-dot\" data-trial=\"{}\"", p.trial_id));
        assert_eq!(drawn, p.seed != 0, "trial {} (seed {})", p.trial_id, p.seed);
    }
    assert_eq!(svg.matches("data-trials=\"15\" data-left-out=\"5\"").count(), 2);
    assert!(svg.contains("class=\"left-out\" data-trials=\"10\""));
    assert!(svg.contains("10 trials left out: no grasp measured"));
    assert!(svg.contains("data so far (running)"));
}

#[test]
fn hold_without_a_measured_grasp_is_no_data() {
    let mut data = sweep(true);
    for p in &mut data.finals {
        p.grasp_pct = None;
    }
    assert!(matches!(render(Figure::Hold, &data), Err(FigureError::NoData)));
    // Checkpoints alone are no final points either.
    let data = FigureData { finals: Vec::new(), ..sweep(true) };
    assert!(matches!(render(Figure::Hold, &data), Err(FigureError::NoData)));
}

#[test]
fn reliable_has_the_interquartile_mean_and_its_interval_per_curriculum_of_finished_trials() {
    let mut data = sweep(false);
    // One trial of C1 · none is still running: it is left out.
    let running = data.finals.iter_mut().find(|p| p.curriculum == "C1" && p.tactile == "none").unwrap();
    running.episode = 1500;
    let running_id = running.trial_id;
    let svg = render(Figure::Reliable, &data).unwrap();
    assert_svg(&svg, "reliable");
    assert_eq!(svg.matches("class=\"reliable-panel\"").count(), 4, "two metrics × two tactile modes");
    assert_eq!(svg.matches("class=\"iqm\"").count(), 20);
    for metric in ["lift_success_pct", "rotations"] {
        for t in TACTILE {
            for c in CURRICULA {
                let mut v: Vec<(u64, f64)> = data
                    .finals
                    .iter()
                    .filter(|p| p.curriculum == c && p.tactile == t && p.trial_id != running_id)
                    .map(|p| (p.seed, if metric == "rotations" { p.rotations.max(0.0) } else { p.lift_success_pct }))
                    .collect();
                v.sort_by_key(|(s, _)| *s);
                let values: Vec<f64> = v.into_iter().map(|(_, x)| x).collect();
                let (iqm, lo, hi) = inference::aggregates::iqm_interval(&values, 1_000, 1, 0.95).unwrap();
                let panel =
                    svg.split("class=\"reliable-panel\"").find(|s| s.contains(&format!("data-tactile=\"{t}\" data-metric=\"{metric}\""))).unwrap();
                let marker = format!("class=\"iqm\" data-curriculum=\"{c}\"");
                let at = panel.find(&marker).unwrap_or_else(|| panic!("{metric} {t} {c}"));
                let tag = &panel[at..at + panel[at..].find('>').unwrap()];
                assert!(tag.contains(&format!("data-trials=\"{}\"", values.len())), "{tag}");
                assert!(
                    tag.contains(&format!("data-iqm=\"{iqm}\""))
                        && tag.contains(&format!("data-lo=\"{lo}\""))
                        && tag.contains(&format!("data-hi=\"{hi}\"")),
                    "{tag}"
                );
            }
        }
    }
    assert!(svg.contains("data so far (running)") && svg.contains("C1 [L | L+R]"));
    let mut none_finished = sweep(true);
    none_finished.finals.iter_mut().for_each(|p| p.episode = 10);
    assert!(matches!(render(Figure::Reliable, &none_finished), Err(FigureError::NoData)));
}
