//! Prints the strict `response_format` object.
fn main() {
    let v = deligrasp_planner::response_format_json_schema();
    println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
}
