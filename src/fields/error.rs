//! The fields layer's one error type: each names the file, what is wrong and where.

use thiserror::Error;

#[derive(Debug, Error, PartialEq)]
pub enum FieldsError {
    /// A companion or main file is not there.
    #[error("{file}: {what} `{name}` is missing")]
    Missing {
        file: String,
        what: String,
        name: String,
    },
    #[error("{file}: invalid XML at line {line}, column {column}: {message}")]
    Xml {
        file: String,
        line: u32,
        column: u32,
        message: String,
    },
    #[error("{file}: corrupt or truncated zip: {message}")]
    Zip { file: String, message: String },
    /// Anything else wrong in a file, at a place (an element, a record, a line).
    #[error("{file}: {place}: {message}")]
    Invalid {
        file: String,
        place: String,
        message: String,
    },
    #[error("{file}: no field in the file ({why})")]
    NoField { file: String, why: String },
    #[error("{file}: --field {wanted:?} matches {found}; the fields are: {candidates}")]
    Select {
        file: String,
        wanted: String,
        found: String,
        candidates: String,
    },
}

impl FieldsError {
    /// The same error, its file named inside the archive `zip` (`a.zip!b/c.xml`).
    pub fn inside(self, zip: &str) -> FieldsError {
        let p = |f: String| format!("{zip}!{f}");
        match self {
            FieldsError::Missing { file, what, name } => FieldsError::Missing {
                file: p(file),
                what,
                name,
            },
            FieldsError::Xml {
                file,
                line,
                column,
                message,
            } => FieldsError::Xml {
                file: p(file),
                line,
                column,
                message,
            },
            FieldsError::Zip { file, message } => FieldsError::Zip {
                file: p(file),
                message,
            },
            FieldsError::Invalid {
                file,
                place,
                message,
            } => FieldsError::Invalid {
                file: p(file),
                place,
                message,
            },
            FieldsError::NoField { file, why } => FieldsError::NoField { file: p(file), why },
            FieldsError::Select {
                file,
                wanted,
                found,
                candidates,
            } => FieldsError::Select {
                file: p(file),
                wanted,
                found,
                candidates,
            },
        }
    }

    pub fn invalid(file: &str, place: impl Into<String>, message: impl Into<String>) -> Self {
        FieldsError::Invalid {
            file: file.to_string(),
            place: place.into(),
            message: message.into(),
        }
    }
}
