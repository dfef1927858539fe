//! Near-miss suggestions for names typed on the command line or in a manifest (vehicles,
//! cycles, profiles, modes): `--vehicle leaf-zeo` answers "did you mean leaf-ze0?" instead of
//! only listing the names.

/// The closest of `candidates` to `typed`, if it is close enough to be a typo: Jaro-Winkler
/// similarity of at least 0.8 on the lower-cased names (the threshold clap uses for its own
/// subcommand and flag suggestions), or `typed` being a prefix of exactly one candidate.
pub fn closest<'a>(typed: &str, candidates: &[&'a str]) -> Option<&'a str> {
    let typed = typed.trim().to_ascii_lowercase();
    if typed.is_empty() {
        return None;
    }
    let mut best: Option<(&'a str, f64)> = None;
    for &candidate in candidates {
        let score = strsim::jaro_winkler(&typed, &candidate.to_ascii_lowercase());
        if score >= 0.8 && best.is_none_or(|(_, s)| score > s) {
            best = Some((candidate, score));
        }
    }
    if best.is_none() {
        let mut prefixed = candidates.iter().filter(|c| c.to_ascii_lowercase().starts_with(&typed));
        if let (Some(only), None) = (prefixed.next(), prefixed.next()) {
            return Some(*only);
        }
    }
    best.map(|(c, _)| c)
}

/// `"did you mean NAME? "` for the closest candidate, or an empty string; meant to lead the
/// "expected" part of an input error (`--vehicle: leaf-zeo: did you mean leaf-ze0? a built-in
/// vehicle (...) or a .toml file`).
pub fn did_you_mean(typed: &str, candidates: &[&str]) -> String {
    match closest(typed, candidates) {
        Some(name) => format!("did you mean {name}? "),
        None => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn typos_find_the_near_name_and_strangers_find_none() {
        let vehicles = ["x5-40e", "leaf-ze0", "leaf-2013-d3"];
        assert_eq!(closest("leaf-zeo", &vehicles), Some("leaf-ze0"));
        assert_eq!(closest("LEAF-ZE1", &vehicles), Some("leaf-ze0"));
        assert_eq!(closest("x5-40", &vehicles), Some("x5-40e"));
        assert_eq!(closest("tesla", &vehicles), None);
        let modes = ["ice", "electric", "hybrid", "plugin"];
        assert_eq!(closest("electirc", &modes), Some("electric"));
        assert_eq!(closest("hybird", &modes), Some("hybrid"));
        assert_eq!(closest("plug", &modes), Some("plugin"));
        assert_eq!(closest("", &modes), None);
        assert_eq!(did_you_mean("nedcc", &["nedc"]), "did you mean nedc? ");
        assert_eq!(did_you_mean("zzz", &["nedc"]), "");
    }
}
