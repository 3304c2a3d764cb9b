//! api.yaml read by a real YAML parser: it must load as an OpenAPI 3.1 document (schemathesis
//! refuses a file that does not), and its paths and methods must be exactly the router's.

use std::collections::BTreeSet;

use yaml_serde::Value;

fn api() -> Value {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/api.yaml")).unwrap();
    yaml_serde::from_str(&text).unwrap_or_else(|e| panic!("api.yaml is not valid YAML: {e}"))
}

#[test]
fn api_yaml_parses_as_openapi_3_1_with_exactly_the_routers_routes() {
    let doc = api();
    assert_eq!(doc["openapi"].as_str(), Some("3.1.0"));
    let paths = doc["paths"].as_mapping().expect("paths is a mapping");
    let documented: BTreeSet<(String, String)> = paths
        .iter()
        .flat_map(|(path, ops)| {
            let path = path.as_str().unwrap().to_string();
            ops.as_mapping()
                .unwrap()
                .keys()
                .filter_map(|m| m.as_str())
                .filter(|m| ["get", "put", "post", "delete", "patch"].contains(m))
                .map(move |m| (m.to_string(), path.clone()))
                .collect::<Vec<_>>()
        })
        .collect();
    let served: BTreeSet<(String, String)> = server::ROUTES.iter().map(|(m, p)| (m.to_string(), p.to_string())).collect();
    assert_eq!(documented, served);
}

#[test]
fn api_yaml_names_every_figure_and_every_metric_the_summary_tests() {
    let doc = api();
    let route = doc["paths"]["/api/sweeps/{id}/figures/{name}"]["get"]["summary"].as_str().expect("the figure route's summary");
    for f in figures::Figure::ALL {
        assert!(route.contains(&format!("`{}.svg`", f.name())), "api.yaml's figure route does not name {}.svg: {route}", f.name());
    }
    let metrics: Vec<&str> = doc["components"]["schemas"]["SummaryMetric"]["enum"]
        .as_sequence()
        .expect("SummaryMetric's enum")
        .iter()
        .filter_map(|v| v.as_str())
        .collect();
    assert_eq!(metrics, server::model::SummaryMetrics::NAMES);
}

/// The property names of a schema in api.yaml's components.
fn schema_properties(doc: &Value, name: &str) -> BTreeSet<String> {
    let properties = doc["components"]["schemas"][name]["properties"].as_mapping().unwrap_or_else(|| panic!("api.yaml's {name} has no properties"));
    properties.keys().map(|k| k.as_str().unwrap().to_string()).collect()
}

/// The keys of a value as the server serialises it.
fn served_keys(value: impl serde::Serialize) -> BTreeSet<String> {
    serde_json::to_value(value).unwrap().as_object().unwrap().keys().cloned().collect()
}

#[test]
fn api_yaml_declares_every_field_of_the_world_the_learner_and_the_trial_spec() {
    let doc = api();
    // Every field a trial's spec carries (`replay_every`, `lr_phase_scales` and `variant` are
    // left out of the JSON when unset, so one spec with them set).
    let mut spec = experiment::TrialSpec::paper("C1", experiment::TactileMode::None, experiment::ObjectSpec::o1(), 1, 10).unwrap();
    spec.replay_every = Some(5);
    spec.lr_phase_scales = vec![1.0, 0.5];
    spec.variant = "v".into();
    assert_eq!(schema_properties(&doc, "TrialSpec"), served_keys(&spec), "TrialSpec in api.yaml against experiment::TrialSpec");
    assert_eq!(
        schema_properties(&doc, "WorldOverrides"),
        served_keys(experiment::SimConfig::default()),
        "WorldOverrides in api.yaml against SimConfig"
    );
    assert_eq!(schema_properties(&doc, "PpoOverrides"), served_keys(experiment::PpoConfig::default()), "PpoOverrides in api.yaml against PpoConfig");
    assert_eq!(schema_properties(&doc, "ObjectSpec"), served_keys(experiment::ObjectSpec::o1()), "ObjectSpec in api.yaml");
    assert_eq!(
        schema_properties(&doc, "Phase"),
        served_keys(&spec.curriculum.phases[0]).into_iter().chain(["until".to_string()]).collect(),
        "Phase in api.yaml"
    );
}
