//! ROS 2 names: namespaces, node names and topic names, validated as rcl does and resolved
//! the ROS way (a relative topic lives in the node's namespace, `~/x` under the node, `/x` is
//! absolute). Substitutions (`{node}`) and remapping rules are not supported.

use thiserror::Error;

/// A name rcl would refuse.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum NameError {
    #[error("{0:?}: empty")]
    Empty(String),
    #[error("{0:?}: a namespace starts with `/`")]
    NotAbsolute(String),
    #[error("{0:?}: ends with `/`")]
    TrailingSlash(String),
    #[error("{0:?}: `//` (an empty token)")]
    EmptyToken(String),
    #[error(
        "{name:?}: token {token:?} must be letters, digits and `_`, and must not start with a digit"
    )]
    Token { name: String, token: String },
    #[error("{0:?}: a node name has no `/`")]
    NodeNameSlash(String),
    #[error("{0:?}: `~` is only allowed as the first token (`~/name`)")]
    Tilde(String),
    #[error("{0:?}: substitutions such as `{{node}}` are not supported")]
    Substitution(String),
}

fn check_token(name: &str, token: &str) -> Result<(), NameError> {
    let bad = || NameError::Token {
        name: name.to_string(),
        token: token.to_string(),
    };
    let mut chars = token.chars();
    match chars.next() {
        None => return Err(NameError::EmptyToken(name.to_string())),
        Some(c) if c.is_ascii_digit() => return Err(bad()),
        Some(c) if !(c.is_ascii_alphanumeric() || c == '_') => return Err(bad()),
        Some(_) => {}
    }
    if chars.all(|c| c.is_ascii_alphanumeric() || c == '_') {
        Ok(())
    } else {
        Err(bad())
    }
}

/// Checks the `/`-separated tokens of `rest` (no leading slash).
fn check_tokens(name: &str, rest: &str) -> Result<(), NameError> {
    if rest.ends_with('/') {
        return Err(NameError::TrailingSlash(name.to_string()));
    }
    rest.split('/').try_for_each(|t| check_token(name, t))
}

/// A node's namespace: `/` or `/a/b`.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Namespace(String);

impl Namespace {
    pub fn parse(text: &str) -> Result<Self, NameError> {
        if text.is_empty() {
            return Err(NameError::Empty(text.into()));
        }
        if text.contains('{') {
            return Err(NameError::Substitution(text.into()));
        }
        let Some(rest) = text.strip_prefix('/') else {
            return Err(NameError::NotAbsolute(text.into()));
        };
        if !rest.is_empty() {
            check_tokens(text, rest)?;
        }
        Ok(Self(text.to_string()))
    }

    pub fn root() -> Self {
        Self("/".into())
    }

    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// `base` under this namespace (`base` without its leading slash).
    fn join(&self, base: &str) -> String {
        if self.0 == "/" {
            format!("/{base}")
        } else {
            format!("{}/{base}", self.0)
        }
    }
}

/// A node's name (one token).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct NodeName(String);

impl NodeName {
    pub fn parse(text: &str) -> Result<Self, NameError> {
        if text.is_empty() {
            return Err(NameError::Empty(text.into()));
        }
        if text.contains('/') {
            return Err(NameError::NodeNameSlash(text.into()));
        }
        check_token(text, text)?;
        Ok(Self(text.to_string()))
    }

    pub fn as_str(&self) -> &str {
        &self.0
    }
}

/// A fully qualified topic name: `/scan`, `/chair1/cmd_vel`.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct TopicName(String);

impl TopicName {
    /// An absolute name as written.
    pub fn parse(text: &str) -> Result<Self, NameError> {
        match text.strip_prefix('/') {
            Some(rest) if !rest.is_empty() => {
                check_tokens(text, rest)?;
                Ok(Self(text.to_string()))
            }
            Some(_) => Err(NameError::EmptyToken(text.into())),
            None => Err(NameError::NotAbsolute(text.into())),
        }
    }

    /// Resolves `text` for the node `node` in `namespace`: `/x` as is, `~/x` under the node,
    /// anything else under the namespace.
    pub fn resolve(text: &str, namespace: &Namespace, node: &NodeName) -> Result<Self, NameError> {
        if text.is_empty() {
            return Err(NameError::Empty(text.into()));
        }
        if text.contains('{') {
            return Err(NameError::Substitution(text.into()));
        }
        if text.starts_with('/') {
            return Self::parse(text);
        }
        let absolute = if text == "~" {
            namespace.join(node.as_str())
        } else if let Some(rest) = text.strip_prefix("~/") {
            if rest.contains('~') {
                return Err(NameError::Tilde(text.into()));
            }
            check_tokens(text, rest)?;
            format!("{}/{rest}", namespace.join(node.as_str()))
        } else {
            if text.contains('~') {
                return Err(NameError::Tilde(text.into()));
            }
            check_tokens(text, text)?;
            namespace.join(text)
        };
        Self::parse(&absolute)
    }

    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl std::fmt::Display for TopicName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn resolve(text: &str, ns: &str) -> Result<String, NameError> {
        let ns = Namespace::parse(ns).expect("ns");
        let node = NodeName::parse("agent").expect("node");
        TopicName::resolve(text, &ns, &node).map(|t| t.0)
    }

    #[test]
    fn names_resolve_as_in_rcl() {
        assert_eq!(resolve("scan", "/").as_deref(), Ok("/scan"));
        assert_eq!(resolve("scan", "/chair1").as_deref(), Ok("/chair1/scan"));
        assert_eq!(resolve("/tf", "/chair1").as_deref(), Ok("/tf"));
        assert_eq!(
            resolve("~/cmd_vel", "/chair1").as_deref(),
            Ok("/chair1/agent/cmd_vel")
        );
        assert_eq!(
            resolve("diff_drive_controller/cmd_vel", "/").as_deref(),
            Ok("/diff_drive_controller/cmd_vel")
        );
    }

    #[test]
    fn bad_names_are_named() {
        assert_eq!(resolve("", "/"), Err(NameError::Empty(String::new())));
        assert!(matches!(
            resolve("scan/", "/"),
            Err(NameError::TrailingSlash(_))
        ));
        assert!(matches!(
            resolve("a//b", "/"),
            Err(NameError::EmptyToken(_))
        ));
        assert!(matches!(
            resolve("2scan", "/"),
            Err(NameError::Token { .. })
        ));
        assert!(matches!(
            resolve("sc-an", "/"),
            Err(NameError::Token { .. })
        ));
        assert!(matches!(resolve("a/~/b", "/"), Err(NameError::Tilde(_))));
        assert!(matches!(
            resolve("{node}/x", "/"),
            Err(NameError::Substitution(_))
        ));
        assert!(matches!(
            Namespace::parse("chair"),
            Err(NameError::NotAbsolute(_))
        ));
        assert!(matches!(
            Namespace::parse("/chair/"),
            Err(NameError::TrailingSlash(_))
        ));
        assert!(matches!(
            NodeName::parse("a/b"),
            Err(NameError::NodeNameSlash(_))
        ));
        assert!(Namespace::parse("/").is_ok());
    }
}
