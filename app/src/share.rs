//! A session as a link: the session's JSON, deflated (`miniz_oxide`) and
//! base64url-encoded into the URL fragment `#session=…` — the fragment
//! never reaches a server. A teacher hands a class one URL; opening it
//! asks before it replaces a student's own autosaved work.

use base64::Engine as _;

use crate::error::AppError;
use crate::session::Session;

/// The fragment's key.
pub const FRAGMENT_KEY: &str = "session=";

/// The longest link the studio makes. Chromium and Firefox open URLs of
/// megabytes; a session with a driven lap (663 state–action pairs and
/// their poses) is ~70 kB as a link, so 256 kB leaves room for a few laps
/// and the demos while staying far below the browsers' limits.
pub const MAX_LINK_BYTES: usize = 256 * 1024;

/// The fragment (without `#`) for `session`, or why it cannot be a link.
pub fn fragment(session: &Session) -> Result<String, AppError> {
    let json = session.to_json();
    let deflated = miniz_oxide::deflate::compress_to_vec(json.as_bytes(), 9);
    let encoded = base64::engine::general_purpose::URL_SAFE_NO_PAD.encode(deflated);
    let fragment = format!("{FRAGMENT_KEY}{encoded}");
    if fragment.len() > MAX_LINK_BYTES {
        return Err(AppError::Format(format!(
            "this session is too large for a link ({} kB compressed, at most {} kB): save it as a file and share the file",
            fragment.len() / 1024,
            MAX_LINK_BYTES / 1024
        )));
    }
    Ok(fragment)
}

/// The session in a URL fragment (with or without `#`); `None` when the
/// fragment holds no session.
pub fn from_fragment(fragment: &str) -> Option<Result<Session, AppError>> {
    let body = fragment.strip_prefix('#').unwrap_or(fragment);
    let encoded = body.strip_prefix(FRAGMENT_KEY)?;
    Some(decode(encoded))
}

fn decode(encoded: &str) -> Result<Session, AppError> {
    let bad = |why: String| AppError::Session(format!("the shared link is damaged: {why}"));
    if encoded.len() > 4 * MAX_LINK_BYTES {
        return Err(bad("it is longer than any link the studio makes".into()));
    }
    let bytes = base64::engine::general_purpose::URL_SAFE_NO_PAD
        .decode(encoded.trim())
        .map_err(|e| bad(e.to_string()))?;
    // Bounded inflation: a session file is at most the studio's limit.
    let json =
        miniz_oxide::inflate::decompress_to_vec_with_limit(&bytes, crate::limits::SESSION_BYTES)
            .map_err(|e| bad(format!("{e:?}")))?;
    let text = String::from_utf8(json).map_err(|e| bad(e.to_string()))?;
    Session::from_json(&text)
}
