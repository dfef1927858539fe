//! HTML rendering with minijinja. The templates live in `templates/` and are embedded with
//! `include_str!`, so the binary needs no files at run time. Their names end in `.html.j2`,
//! which turns on minijinja's HTML auto-escaping: every string from the context (route
//! names, file names, vehicle names, notes) is escaped. The only markup passed through
//! unescaped is the SVG the chart module generated (`|safe` in the chart macro), whose text
//! plotters escapes itself and which carries no user strings (legends are HTML).

use minijinja::{Environment, UndefinedBehavior};

use super::Page;

/// The embedded templates, by name.
pub const TEMPLATES: &[(&str, &str)] = &[
    ("report.html.j2", include_str!("../../templates/report.html.j2")),
    ("partials/macros.html.j2", include_str!("../../templates/partials/macros.html.j2")),
    ("partials/style.html.j2", include_str!("../../templates/partials/style.html.j2")),
];

/// A template environment with the embedded templates, strict about undefined variables.
pub fn environment() -> anyhow::Result<Environment<'static>> {
    let mut env = Environment::new();
    env.set_undefined_behavior(UndefinedBehavior::Strict);
    for (name, source) in TEMPLATES {
        env.add_template(name, source)?;
    }
    Ok(env)
}

/// Renders the report page.
pub fn render_page(page: &Page) -> anyhow::Result<String> {
    let env = environment()?;
    let template = env.get_template("report.html.j2")?;
    let html = template.render(minijinja::context! { page => page })?;
    Ok(html)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn templates_escape_user_strings() {
        let env = environment().unwrap();
        let tmpl = env.template_from_named_str("probe.html.j2", "<h1>{{ name }}</h1>").unwrap();
        let out = tmpl.render(minijinja::context! { name => "<script>alert('x')</script>" }).unwrap();
        assert!(!out.contains("<script>"), "{out}");
        assert!(out.contains("&lt;script&gt;"), "{out}");
        assert!(tmpl.render(minijinja::context! {}).is_err(), "strict undefined");
    }
}
