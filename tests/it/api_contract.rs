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
