//! `index.html`: every figure with a one-line caption, and the summary as a table. One
//! self-contained file next to the PNGs (relative links), readable from disk without a server.

use serde_json::Value;

/// One figure on the page.
#[derive(Debug, Clone)]
pub struct Figure {
    pub file: String,
    pub title: String,
    pub caption: String,
}

/// The page: every figure, the figures not drawn and why, each fault and how the gait healed
/// (`faults`, one line each), and the summary.
pub fn index_html(heading: &str, figures: &[Figure], skipped: &[(String, String)], faults: &[String], summary: &Value) -> String {
    let mut html = String::new();
    html.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    html.push_str(&format!("<title>{}</title>\n", escape(heading)));
    html.push_str(
        "<style>body{font-family:sans-serif;max-width:1650px;margin:2em auto;padding:0 1em;color:#222}\
         img{max-width:100%;border:1px solid #ccc}figure{margin:2em 0}figcaption{margin-top:.4em}\
         table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:.25em .6em;text-align:left}\
         td.v{font-family:monospace;overflow-wrap:anywhere}</style>\n</head>\n<body>\n",
    );
    html.push_str(&format!("<h1>{}</h1>\n", escape(heading)));
    for figure in figures {
        html.push_str(&format!(
            "<figure id=\"{id}\">\n<h2>{title}</h2>\n<img src=\"{file}\" alt=\"{title}\">\n<figcaption>{caption}</figcaption>\n</figure>\n",
            id = escape(figure.file.trim_end_matches(".png")),
            title = escape(&figure.title),
            file = escape(&figure.file),
            caption = escape(&figure.caption),
        ));
    }
    if !skipped.is_empty() {
        html.push_str("<h2>Figures not drawn</h2>\n<ul>\n");
        for (file, why) in skipped {
            html.push_str(&format!("<li>{}: {}</li>\n", escape(file), escape(why)));
        }
        html.push_str("</ul>\n");
    }
    if !faults.is_empty() {
        html.push_str("<h2>Faults and healing</h2>\n<ul>\n");
        for fault in faults {
            html.push_str(&format!("<li>{}</li>\n", escape(fault)));
        }
        html.push_str("</ul>\n");
    }
    html.push_str("<h2>Summary (recomputed from the recording: summary.json)</h2>\n<table>\n<tr><th>field</th><th>value</th></tr>\n");
    for (key, value) in flatten("", summary) {
        html.push_str(&format!("<tr><td>{}</td><td class=\"v\">{}</td></tr>\n", escape(&key), escape(&value)));
    }
    html.push_str("</table>\n</body>\n</html>\n");
    html
}

/// Nested objects as dotted keys; arrays and scalars as compact JSON.
fn flatten(prefix: &str, value: &Value) -> Vec<(String, String)> {
    match value {
        Value::Object(map) => {
            map.iter().flat_map(|(k, v)| flatten(&if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") }, v)).collect()
        }
        Value::String(s) => vec![(prefix.to_string(), s.clone())],
        other => vec![(prefix.to_string(), other.to_string())],
    }
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_page_links_every_figure_and_escapes_text() {
        let figures = vec![Figure { file: "gait_diagram.png".into(), title: "Gait <diagram>".into(), caption: "a & b".into() }];
        let page = index_html("run", &figures, &[], &["L2 down <1 s".into()], &serde_json::json!({"a": {"b": 1}, "c": "x"}));
        assert!(page.contains("src=\"gait_diagram.png\""));
        assert!(page.contains("<h2>Faults and healing</h2>") && page.contains("<li>L2 down &lt;1 s</li>"));
        assert!(page.contains("Gait &lt;diagram&gt;") && page.contains("a &amp; b"));
        assert!(page.contains("<td>a.b</td><td class=\"v\">1</td>"));
    }
}
