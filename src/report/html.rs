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
    ("portfolio_index.html.j2", include_str!("../../templates/portfolio_index.html.j2")),
];

/// A template environment with the embedded templates, strict about undefined variables.
pub fn environment() -> anyhow::Result<Environment<'static>> {
    let mut env = Environment::new();
    env.set_undefined_behavior(UndefinedBehavior::Strict);
    env.set_formatter(page_formatter);
    env.add_filter("css_string", css_string);
    for (name, source) in TEMPLATES {
        env.add_template(name, source)?;
    }
    Ok(env)
}

/// The formatter of every page: a string from the context has its control characters (but
/// line feeds, returns and tabs), line and paragraph separators and bidirectional controls
/// escaped (`text::escape_for_page`) before minijinja's HTML escaping, so no raw ESC, NUL or
/// right-to-left override from an input reaches a page. Markup marked safe (the charts' SVG)
/// is passed through as it is.
pub fn page_formatter(
    out: &mut minijinja::Output,
    state: &minijinja::State,
    value: &minijinja::Value,
) -> Result<(), minijinja::Error> {
    if let Some(text) = value.as_str()
        && !value.is_safe()
        && let std::borrow::Cow::Owned(escaped) = crate::text::escape_for_page(text)
    {
        return minijinja::escape_formatter(out, state, &minijinja::Value::from(escaped));
    }
    minijinja::escape_formatter(out, state, value)
}

/// A CSS string literal of any text (for `@page` margin boxes, which print the route title
/// on every page): every character outside `[A-Za-z0-9 ,.-]` becomes a six-digit CSS escape
/// followed by the one space that ends an escape (and that CSS drops), so the text can neither
/// end the string nor the `<style>` element, and a space after the character survives.
fn css_string(text: String) -> minijinja::Value {
    let mut out = String::from("\"");
    for c in text.chars() {
        if c.is_ascii_alphanumeric() || matches!(c, ' ' | ',' | '.' | '-') {
            out.push(c);
        } else {
            out.push_str(&format!("\\{:06x} ", c as u32));
        }
    }
    out.push('"');
    minijinja::Value::from_safe_string(out)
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
        let css = env.template_from_named_str("css.html.j2", "{{ t|css_string }}").unwrap();
        let out = css.render(minijinja::context! { t => "Ring </style> \"x\" & ü" }).unwrap();
        assert_eq!(out, "\"Ring \\00003c \\00002f style\\00003e  \\000022 x\\000022  \\000026  \\0000fc \"");
    }
}
