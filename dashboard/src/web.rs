//! The HTTP side: the page, sign-in, the state-changing API, the recorded sessions of driving
//! (list and replay for everyone signed in; start, end, pin, annotate and export for clinicians,
//! see [`crate::drives`]) and the WebSocket.
//!
//! Protection, in the order it is checked on every state-changing request: the `Origin`
//! header must be one of the allowed origins; the session must be signed in; the
//! `X-CSRF-Token` header must equal the session's token; the role must be `clinician`. The
//! WebSocket upgrade checks the origin and the session. Each refusal is a JSON
//! `{"ok": false, "error": "..."}` that names the problem, and changes nothing.
//!
//! Sign-in is limited per client address and per user ([`crate::limits`]); a session ends when
//! its user signs out or after `session_idle_s` idle ([`crate::sessions`]), and its WebSockets
//! are closed at once. Over HTTPS every reply carries `Strict-Transport-Security` and the
//! session cookie is `Secure`. Each audit line is on disk before the reply goes.

use std::net::{IpAddr, Ipv4Addr};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use axum::Router;
use axum::body::Bytes;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{ConnectInfo, FromRequestParts, Path, RawQuery, State};
use axum::http::{HeaderMap, HeaderName, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use serde::{Deserialize, Serialize};
use tokio::sync::broadcast::error::RecvError;
use tower_sessions::cookie::SameSite;
use tower_sessions::{Expiry, MemoryStore, Session, SessionManagerLayer};
use wheelchair_schemas::bus::{GoalRequest, ModeRequestMsg, StopRequest};
use wheelchair_schemas::keys::{self, ChairId, suffix};
use wheelchair_schemas::sessions::{PSEUDONYM_RULE, SessionRequest, is_pseudonym};

use crate::audit::{AuditLog, AuditOptions, AuditRecord, now_rfc3339};
use crate::bus::Bus;
use crate::config::{Config, Role, verify_password};
use crate::drives::{self, DriveError, FileStream};
use crate::limits::{SignInLimits, Subject};
use crate::sessions::{CLOSE_SIGNED_OUT, Sessions};
use crate::tls::ClientAddr;

const INDEX_HTML: &str = include_str!("../web/index.html");
const APP_JS: &str = include_str!("../web/app.js");
const STYLE_CSS: &str = include_str!("../web/style.css");

/// The header that carries the CSRF token.
pub const CSRF_HEADER: &str = "x-csrf-token";
/// The session cookie's name.
pub const SESSION_COOKIE: &str = "wheelchair_session";

const KEY_USER: &str = "user";
/// A `ctl/*` request waits for the chair's answer this much longer than the chair may take.
const TRANSPORT_MARGIN: Duration = Duration::from_secs(1);
/// Password checks run at once (each Argon2 check holds 19 MiB while it runs).
const VERIFY_AT_ONCE: usize = 2;

/// Who is signed in, as kept in the session.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Identity {
    pub user: String,
    pub role: Role,
    pub csrf: String,
    /// this sign-in's id in [`Sessions`]
    pub sid: String,
}

#[derive(Debug)]
struct Inner {
    config: Config,
    bus: Bus,
    audit: Arc<AuditLog>,
    origins: Vec<String>,
    /// served over HTTPS (HSTS, `Secure` cookies)
    https: bool,
    sessions: Sessions,
    limits: Mutex<SignInLimits>,
    /// Argon2 checks under way at once
    verifying: tokio::sync::Semaphore,
    /// verified against when the user name is unknown, so both failures take as long
    dummy_hash: String,
}

/// What every handler shares.
#[derive(Debug, Clone)]
pub struct AppState(Arc<Inner>);

impl AppState {
    /// `own_origins` are the dashboard's own addresses (e.g. `http://127.0.0.1:8080`),
    /// allowed beside `config.allowed_origins`.
    /// Over HTTPS when `config` has a certificate. Inside a tokio runtime, also starts the task
    /// that ends idle sessions.
    pub fn new(config: Config, bus: Bus, own_origins: Vec<String>) -> anyhow::Result<Self> {
        let audit = Arc::new(AuditLog::open(AuditOptions {
            path: config.audit_log.clone(),
            max_bytes: config.audit_max_bytes,
            keep: config.audit_keep,
        })?);
        let mut origins = config.allowed_origins.clone();
        origins.extend(own_origins);
        let dummy_hash = crate::config::hash_password(&crate::config::random_token(16))?;
        let state = Self(Arc::new(Inner {
            https: config.tls.is_some(),
            sessions: Sessions::new(Duration::from_secs(config.session_idle_s)),
            limits: Mutex::new(SignInLimits::new(config.sign_in)),
            verifying: tokio::sync::Semaphore::new(VERIFY_AT_ONCE),
            config,
            bus,
            audit,
            origins,
            dummy_hash,
        }));
        if tokio::runtime::Handle::try_current().is_ok() {
            tokio::spawn(expire_sessions(Arc::downgrade(&state.0)));
        }
        Ok(state)
    }

    /// The live sessions.
    pub fn sessions(&self) -> &Sessions {
        &self.0.sessions
    }

    /// Appends `record` to the audit log and waits until it is on disk.
    async fn audit(&self, record: AuditRecord) {
        let log = Arc::clone(&self.0.audit);
        // the error is on stderr already; the request has happened, its reply still goes
        let _ = tokio::task::spawn_blocking(move || log.record(&record)).await;
    }
}

/// Ends idle sessions once a second (closing their WebSockets), with an audit line each.
async fn expire_sessions(state: std::sync::Weak<Inner>) {
    let mut every = tokio::time::interval(Duration::from_secs(1));
    loop {
        every.tick().await;
        let Some(inner) = state.upgrade() else { return };
        let state = AppState(inner);
        for (sid, e) in state.0.sessions.idle(Instant::now()) {
            state.audit(expiry_record(&e)).await;
            state.0.sessions.end_expired(&sid);
        }
    }
}

fn expiry_record(e: &crate::sessions::Expired) -> AuditRecord {
    AuditRecord {
        time: now_rfc3339(),
        user: e.user.clone(),
        role: e.role.into(),
        chair: None,
        action: "expired".into(),
        request: serde_json::Value::Null,
        outcome: "expired".into(),
        error: None,
        address: None,
    }
}

/// The origins a dashboard bound to `addr` serves itself from over plain HTTP.
pub fn own_origins(addr: std::net::SocketAddr) -> Vec<String> {
    own_origins_of("http", addr)
}

/// The origins a dashboard bound to `addr` serves itself from, with `scheme` (`http` or
/// `https`): the address as bound, and `localhost` when it is loopback.
pub fn own_origins_of(scheme: &str, addr: std::net::SocketAddr) -> Vec<String> {
    let port = addr.port();
    let mut v = vec![format!("{scheme}://{addr}")];
    if addr.ip().is_loopback() {
        v.push(format!("{scheme}://localhost:{port}"));
    }
    v
}

/// The client's address (unspecified when the app runs without a listener, as in tests).
#[derive(Debug, Clone, Copy)]
struct Client(IpAddr);

impl<S: Send + Sync> FromRequestParts<S> for Client {
    type Rejection = std::convert::Infallible;

    async fn from_request_parts(
        parts: &mut axum::http::request::Parts,
        _state: &S,
    ) -> Result<Self, Self::Rejection> {
        let ip = parts
            .extensions
            .get::<ConnectInfo<ClientAddr>>()
            .map_or(IpAddr::V4(Ipv4Addr::UNSPECIFIED), |c| c.0.0.ip());
        Ok(Client(ip))
    }
}

/// A refusal: status and a message naming the problem.
#[derive(Debug)]
pub struct ApiError(StatusCode, String);

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        // a refusal quotes at most a short excerpt of what it refuses
        let body =
            serde_json::json!({"ok": false, "error": wheelchair_core::refusal::shorten(&self.1)});
        (self.0, axum::Json(body)).into_response()
    }
}

fn err(status: StatusCode, msg: impl Into<String>) -> ApiError {
    ApiError(status, msg.into())
}

fn session_err(e: tower_sessions::session::Error) -> ApiError {
    err(
        StatusCode::INTERNAL_SERVER_ERROR,
        format!("session store: {e}"),
    )
}

/// The app: routes, session layer, security headers.
pub fn router(state: AppState) -> Router {
    let config = &state.0.config;
    let sessions = SessionManagerLayer::new(MemoryStore::default())
        .with_name(SESSION_COOKIE)
        .with_secure(config.secure_cookies || state.0.https)
        .with_http_only(true)
        .with_same_site(SameSite::Strict)
        .with_expiry(Expiry::OnInactivity(time::Duration::seconds(
            i64::try_from(config.session_idle_s).unwrap_or(i64::MAX),
        )));
    Router::new()
        .route("/", get(index))
        .route("/app.js", get(app_js))
        .route("/style.css", get(style_css))
        .route("/api/login", post(login))
        .route("/api/logout", post(logout))
        .route("/api/me", get(me))
        .route("/api/chairs", get(chairs))
        .route("/api/chairs/{chair}/goals", post(ctl_goals))
        .route("/api/chairs/{chair}/mode", post(ctl_mode))
        .route("/api/chairs/{chair}/stop", post(ctl_stop))
        .route("/api/chairs/{chair}/session", post(ctl_session))
        .route("/api/chairs/{chair}/sessions", get(drive_list))
        .route(
            "/api/chairs/{chair}/sessions/{id}/replay",
            get(drive_replay),
        )
        .route(
            "/api/chairs/{chair}/sessions/{id}/download/{file}",
            get(drive_download),
        )
        .route("/api/ws", get(websocket))
        .layer(sessions)
        .layer(axum::middleware::map_response_with_state(
            state.clone(),
            security_headers,
        ))
        .with_state(state)
}

async fn security_headers(State(state): State<AppState>, mut response: Response) -> Response {
    let h = response.headers_mut();
    if state.0.https
        && let Ok(v) = HeaderValue::from_str(&format!(
            "max-age={}; includeSubDomains",
            state.0.config.hsts_max_age_s
        ))
    {
        h.insert(header::STRICT_TRANSPORT_SECURITY, v);
    }
    h.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static(
            "default-src 'self'; img-src 'self' data:; connect-src 'self'; frame-ancestors 'none'",
        ),
    );
    h.insert(header::X_FRAME_OPTIONS, HeaderValue::from_static("DENY"));
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    h.insert(
        header::REFERRER_POLICY,
        HeaderValue::from_static("no-referrer"),
    );
    response
}

async fn index() -> impl IntoResponse {
    (
        [(header::CONTENT_TYPE, "text/html; charset=utf-8")],
        INDEX_HTML,
    )
}
async fn app_js() -> impl IntoResponse {
    (
        [(header::CONTENT_TYPE, "text/javascript; charset=utf-8")],
        APP_JS,
    )
}
async fn style_css() -> impl IntoResponse {
    (
        [(header::CONTENT_TYPE, "text/css; charset=utf-8")],
        STYLE_CSS,
    )
}

/// The request's `Origin` must be present and allowed.
fn check_origin(state: &AppState, headers: &HeaderMap) -> Result<(), ApiError> {
    let origin = headers
        .get(header::ORIGIN)
        .ok_or_else(|| err(StatusCode::FORBIDDEN, "missing Origin header"))?
        .to_str()
        .unwrap_or("");
    if state.0.origins.iter().any(|o| o == origin) {
        Ok(())
    } else {
        Err(err(
            StatusCode::FORBIDDEN,
            format!("origin {origin:?} is not allowed"),
        ))
    }
}

/// Who is signed in on `session`, if its sign-in is still live (this is activity: it keeps the
/// session from expiring). A session that ended is cleared.
async fn identity(state: &AppState, session: &Session) -> Result<Option<Identity>, ApiError> {
    let Some(who) = session
        .get::<Identity>(KEY_USER)
        .await
        .map_err(session_err)?
    else {
        return Ok(None);
    };
    if state.0.sessions.touch(&who.sid, Instant::now()) {
        Ok(Some(who))
    } else {
        session.flush().await.map_err(session_err)?;
        Ok(None)
    }
}

/// Equal-time comparison of two tokens.
fn same_token(a: &str, b: &str) -> bool {
    a.len() == b.len()
        && a.bytes()
            .zip(b.bytes())
            .fold(0u8, |acc, (x, y)| acc | (x ^ y))
            == 0
}

/// Origin, sign-in and CSRF token of a state-changing request.
async fn signed_in_change(
    state: &AppState,
    session: &Session,
    headers: &HeaderMap,
) -> Result<Identity, ApiError> {
    check_origin(state, headers)?;
    let who = identity(state, session)
        .await?
        .ok_or_else(|| err(StatusCode::UNAUTHORIZED, "not signed in"))?;
    let token = headers
        .get(CSRF_HEADER)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("");
    if token.is_empty() {
        return Err(err(
            StatusCode::FORBIDDEN,
            format!("missing {CSRF_HEADER} header (cross-site request forgery protection)"),
        ));
    }
    if !same_token(token, &who.csrf) {
        return Err(err(
            StatusCode::FORBIDDEN,
            format!("{CSRF_HEADER} does not match this session"),
        ));
    }
    Ok(who)
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct LoginBody {
    user: String,
    password: String,
}

#[derive(Debug, Serialize)]
struct MeReply {
    ok: bool,
    user: String,
    role: Role,
    csrf: String,
}

fn me_reply(who: &Identity) -> axum::Json<MeReply> {
    axum::Json(MeReply {
        ok: true,
        user: who.user.clone(),
        role: who.role,
        csrf: who.csrf.clone(),
    })
}

fn parse_body<T: serde::de::DeserializeOwned>(body: &[u8]) -> Result<T, ApiError> {
    let mut de = serde_json::Deserializer::from_slice(body);
    let v = serde_path_to_error::deserialize::<_, T>(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let msg = if path == "." {
            format!("invalid request body: {inner}")
        } else {
            format!("invalid request body: `{path}`: {inner}")
        };
        err(StatusCode::BAD_REQUEST, msg)
    })?;
    de.end().map_err(|e| {
        err(
            StatusCode::BAD_REQUEST,
            format!("invalid request body: {e}"),
        )
    })?;
    Ok(v)
}

async fn login(
    State(state): State<AppState>,
    Client(address): Client,
    session: Session,
    headers: HeaderMap,
    body: Bytes,
) -> Result<Response, ApiError> {
    check_origin(&state, &headers)?;
    let body: LoginBody = parse_body(&body)?;
    let user = state.0.config.users.get(&body.user).cloned();
    let record = |action: &str, outcome: &str, role: &str, error: Option<String>| AuditRecord {
        time: now_rfc3339(),
        user: body.user.chars().take(64).collect(),
        role: role.into(),
        chair: None,
        action: action.into(),
        request: serde_json::Value::Null,
        outcome: outcome.into(),
        error,
        address: Some(address.to_string()),
    };
    // the limits first: a refused attempt checks no password
    let begun = {
        let mut limits = match state.0.limits.lock() {
            Ok(l) => l,
            Err(poisoned) => poisoned.into_inner(),
        };
        limits.begin(address, &body.user, user.is_some(), Instant::now())
    };
    let lockouts = match begun {
        Ok(lockouts) => lockouts,
        Err(wait) => {
            let secs = wait.retry_after.as_secs_f64().ceil().max(1.0) as u64;
            let who = match wait.by {
                Subject::Address => "from this address",
                Subject::User => "for this user",
            };
            let mut response = err(
                StatusCode::TOO_MANY_REQUESTS,
                format!("too many failed sign-ins {who}: try again in {secs} s"),
            )
            .into_response();
            if let Ok(v) = HeaderValue::from_str(&secs.to_string()) {
                response.headers_mut().insert(header::RETRY_AFTER, v);
            }
            return Ok(response);
        }
    };
    let hash = user
        .as_ref()
        .map_or(state.0.dummy_hash.clone(), |u| u.password_hash.clone());
    let password = body.password.clone();
    // each Argon2 check takes 19 MiB: at most VERIFY_AT_ONCE at a time, whatever the number of
    // addresses signing in at once
    let permit = state.0.verifying.acquire().await.map_err(|_| {
        err(
            StatusCode::SERVICE_UNAVAILABLE,
            "the dashboard is shutting down",
        )
    })?;
    let matches = tokio::task::spawn_blocking(move || verify_password(&password, &hash))
        .await
        .unwrap_or(false);
    drop(permit);
    let Some(user) = user.filter(|_| matches) else {
        state.audit(record("login", "refused", "", None)).await;
        for l in lockouts {
            let by = match l.by {
                Subject::Address => format!("address {address}"),
                Subject::User => "user (every address)".to_string(),
            };
            let msg = format!(
                "too many failed sign-ins: {by} must wait {} s between attempts",
                l.duration.as_secs()
            );
            state
                .audit(record("lockout", "locked", "", Some(msg)))
                .await;
        }
        return Err(err(StatusCode::UNAUTHORIZED, "wrong user name or password"));
    };
    match state.0.limits.lock() {
        Ok(mut l) => l.succeeded(address, &user.name),
        Err(poisoned) => poisoned.into_inner().succeeded(address, &user.name),
    }
    // a new session id at sign-in (no session fixation)
    session.cycle_id().await.map_err(session_err)?;
    let who = Identity {
        user: user.name.clone(),
        role: user.role,
        csrf: crate::config::random_token(32),
        sid: crate::config::random_token(24),
    };
    session.insert(KEY_USER, &who).await.map_err(session_err)?;
    state
        .0
        .sessions
        .begin(&who.sid, &who.user, who.role.as_str(), Instant::now());
    state
        .audit(record("login", "accepted", user.role.as_str(), None))
        .await;
    Ok(me_reply(&who).into_response())
}

async fn logout(
    State(state): State<AppState>,
    session: Session,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let who = signed_in_change(&state, &session, &headers).await?;
    // ends the sign-in everywhere it is used: its WebSockets close now
    state.0.sessions.sign_out(&who.sid);
    session.flush().await.map_err(session_err)?;
    state
        .audit(AuditRecord {
            time: now_rfc3339(),
            user: who.user,
            role: who.role.as_str().into(),
            chair: None,
            action: "logout".into(),
            request: serde_json::Value::Null,
            outcome: "accepted".into(),
            error: None,
            address: None,
        })
        .await;
    Ok(axum::Json(serde_json::json!({"ok": true})).into_response())
}

async fn me(State(state): State<AppState>, session: Session) -> Result<Response, ApiError> {
    match identity(&state, &session).await? {
        Some(who) => Ok(me_reply(&who).into_response()),
        None => Err(err(StatusCode::UNAUTHORIZED, "not signed in")),
    }
}

async fn chairs(State(state): State<AppState>, session: Session) -> Result<Response, ApiError> {
    identity(&state, &session)
        .await?
        .ok_or_else(|| err(StatusCode::UNAUTHORIZED, "not signed in"))?;
    Ok(axum::Json(serde_json::json!({"ok": true, "chairs": state.0.bus.chairs()})).into_response())
}

/// The common path of `ctl/*`: checks, role, the agent's reply, the audit line.
async fn control(
    state: AppState,
    session: Session,
    headers: HeaderMap,
    chair: String,
    ctl: &'static str,
    request: Result<serde_json::Value, ApiError>,
) -> Result<Response, ApiError> {
    let who = signed_in_change(&state, &session, &headers).await?;
    let audit = |outcome: &str, request: serde_json::Value, error: Option<String>| {
        state.audit(AuditRecord {
            time: now_rfc3339(),
            user: who.user.clone(),
            role: who.role.as_str().into(),
            chair: Some(chair.clone()),
            action: ctl.into(),
            request,
            outcome: outcome.into(),
            error,
            address: None,
        })
    };
    if !who.role.may_control() {
        let msg = format!(
            "{} is signed in as a viewer: only a clinician may do this",
            who.user
        );
        audit("forbidden", request.unwrap_or_default(), Some(msg.clone())).await;
        return Err(err(StatusCode::FORBIDDEN, msg));
    }
    let mut request = request?;
    let id = ChairId::parse(&chair).map_err(|e| err(StatusCode::NOT_FOUND, e))?;
    if !state.0.bus.is_alive(id.as_str()) {
        return Err(err(
            StatusCode::NOT_FOUND,
            format!("no live chair with id {chair:?}"),
        ));
    }
    if let Some(obj) = request.as_object_mut() {
        // the agent ignores fields it does not know; it is the "who" of the agent's own log
        obj.insert("by".into(), serde_json::Value::String(who.user.clone()));
    }
    let bytes = serde_json::to_vec(&request).unwrap_or_default();
    // never give up before the chair has had its time to answer (or to refuse)
    let timeout = state
        .0
        .bus
        .request_timeout()
        .max(keys::ctl_answer_within(ctl) + TRANSPORT_MARGIN);
    match state.0.bus.request_within(&id, ctl, bytes, timeout).await {
        Ok(reply) => {
            let status = if reply.ok {
                audit("accepted", request, None).await;
                StatusCode::OK
            } else {
                audit("refused", request, reply.error.clone()).await;
                StatusCode::UNPROCESSABLE_ENTITY
            };
            Ok((status, axum::Json(reply)).into_response())
        }
        Err(e) => {
            audit("failed", request, Some(e.clone())).await;
            Err(err(StatusCode::GATEWAY_TIMEOUT, e))
        }
    }
}

fn as_value<T: Serialize>(body: Result<T, ApiError>) -> Result<serde_json::Value, ApiError> {
    body.and_then(|b| {
        serde_json::to_value(b).map_err(|e| err(StatusCode::BAD_REQUEST, e.to_string()))
    })
}

async fn ctl_goals(
    State(state): State<AppState>,
    session: Session,
    headers: HeaderMap,
    Path(chair): Path<String>,
    body: Bytes,
) -> Result<Response, ApiError> {
    let request = as_value(parse_body::<GoalRequest>(&body));
    control(state, session, headers, chair, suffix::CTL_GOALS, request).await
}

async fn ctl_mode(
    State(state): State<AppState>,
    session: Session,
    headers: HeaderMap,
    Path(chair): Path<String>,
    body: Bytes,
) -> Result<Response, ApiError> {
    let request = as_value(parse_body::<ModeRequestMsg>(&body));
    control(state, session, headers, chair, suffix::CTL_MODE, request).await
}

async fn ctl_stop(
    State(state): State<AppState>,
    session: Session,
    headers: HeaderMap,
    Path(chair): Path<String>,
    body: Bytes,
) -> Result<Response, ApiError> {
    let body = if body.iter().all(u8::is_ascii_whitespace) {
        Bytes::from_static(b"{}")
    } else {
        body
    };
    let request = as_value(parse_body::<StopRequest>(&body));
    control(state, session, headers, chair, suffix::CTL_STOP, request).await
}

/// `ctl/session` (start, end, pin, unpin, annotate a recorded session). The body is checked
/// here first: a driver that is not a pseudonym is refused before it reaches the chair or the
/// audit log, and ids must be session ids.
async fn ctl_session(
    State(state): State<AppState>,
    session: Session,
    headers: HeaderMap,
    Path(chair): Path<String>,
    body: Bytes,
) -> Result<Response, ApiError> {
    let request = parse_body::<SessionRequest>(&body).and_then(|r| {
        match &r {
            SessionRequest::Start { driver, .. } => {
                if driver.as_deref().is_some_and(|d| !is_pseudonym(d)) {
                    // the refused value is not quoted: it may be a name
                    return Err(err(
                        StatusCode::BAD_REQUEST,
                        format!("`driver`: must be {PSEUDONYM_RULE}"),
                    ));
                }
            }
            SessionRequest::End {} => {}
            SessionRequest::Pin { id }
            | SessionRequest::Unpin { id }
            | SessionRequest::Annotate { id, .. } => {
                drives::check_id(id).map_err(drive_err)?;
            }
        }
        Ok(r)
    });
    control(
        state,
        session,
        headers,
        chair,
        suffix::CTL_SESSION,
        as_value(request),
    )
    .await
}

fn drive_err(e: DriveError) -> ApiError {
    ApiError(e.0, e.1)
}

/// Signed in (any role) and a live chair: who, and the chair's id.
async fn drive_reader(
    state: &AppState,
    session: &Session,
    chair: &str,
) -> Result<(Identity, ChairId), ApiError> {
    let who = identity(state, session)
        .await?
        .ok_or_else(|| err(StatusCode::UNAUTHORIZED, "not signed in"))?;
    let id = live_chair(state, chair)?;
    Ok((who, id))
}

fn live_chair(state: &AppState, chair: &str) -> Result<ChairId, ApiError> {
    let id = ChairId::parse(chair).map_err(|e| err(StatusCode::NOT_FOUND, e))?;
    if !state.0.bus.is_alive(id.as_str()) {
        return Err(err(
            StatusCode::NOT_FOUND,
            format!("no live chair with id {chair:?}"),
        ));
    }
    Ok(id)
}

/// The sessions a chair keeps (viewers and clinicians).
async fn drive_list(
    State(state): State<AppState>,
    session: Session,
    Path(chair): Path<String>,
) -> Result<Response, ApiError> {
    let (_, id) = drive_reader(&state, &session, &chair).await?;
    let list = drives::list(&state.0.bus, &id).await.map_err(drive_err)?;
    Ok(axum::Json(serde_json::json!({"ok": true, "list": list})).into_response())
}

/// Whether the replay's query asks for the compact form: `compact=1`, or nothing (`compact=0`
/// or no query: the whole JSONL). Anything else is refused, naming it.
fn replay_compact(query: Option<&str>) -> Result<bool, ApiError> {
    let mut compact = false;
    for pair in query.unwrap_or("").split('&').filter(|p| !p.is_empty()) {
        match pair {
            "compact=1" => compact = true,
            "compact=0" => compact = false,
            other => {
                return Err(err(
                    StatusCode::BAD_REQUEST,
                    format!(
                        "replay parameter {}: the only one is compact=1 (or compact=0)",
                        wheelchair_core::refusal::quote(other)
                    ),
                ));
            }
        }
    }
    Ok(compact)
}

/// A session's JSONL for the page's replay (viewers and clinicians), chunk by chunk; with
/// `?compact=1` in the compact form of [`drives::Compact`].
async fn drive_replay(
    State(state): State<AppState>,
    session: Session,
    Path((chair, sid)): Path<(String, String)>,
    RawQuery(query): RawQuery,
) -> Result<Response, ApiError> {
    let (_, id) = drive_reader(&state, &session, &chair).await?;
    drives::check_id(&sid).map_err(drive_err)?;
    let compact = replay_compact(query.as_deref())?;
    let file = FileStream::open(
        &state.0.bus,
        &id,
        &sid,
        wheelchair_schemas::sessions::SessionFile::Jsonl,
        state.0.config.session_chunk_bytes,
    )
    .await
    .map_err(drive_err)?;
    let total = file.total();
    if compact {
        // its length is known once the whole file went through: no Content-Length
        return Ok((
            [
                (header::CONTENT_TYPE, "application/x-ndjson".to_string()),
                (
                    HeaderName::from_static("x-session-bytes"),
                    total.to_string(),
                ),
            ],
            axum::body::Body::from_stream(drives::compact_stream(
                file.into_stream(),
                drives::COMPACT_EVERY_S,
            )),
        )
            .into_response());
    }
    Ok((
        [
            (header::CONTENT_TYPE, "application/x-ndjson".to_string()),
            (header::CONTENT_LENGTH, total.to_string()),
        ],
        axum::body::Body::from_stream(file.into_stream()),
    )
        .into_response())
}

/// A session's `.jsonl` or `.rrd` as a download (clinicians only), chunk by chunk; every
/// export, and every refused one, is an audit line, on disk before the first byte goes.
async fn drive_download(
    State(state): State<AppState>,
    session: Session,
    Path((chair, sid, file)): Path<(String, String, String)>,
) -> Result<Response, ApiError> {
    let who = identity(&state, &session)
        .await?
        .ok_or_else(|| err(StatusCode::UNAUTHORIZED, "not signed in"))?;
    let audit = |outcome: &str, request: serde_json::Value, error: Option<String>| {
        state.audit(AuditRecord {
            time: now_rfc3339(),
            user: who.user.clone(),
            role: who.role.as_str().into(),
            chair: Some(chair.chars().take(64).collect()),
            action: "export".into(),
            request,
            outcome: outcome.into(),
            error,
            address: None,
        })
    };
    let short = |s: &str| -> String { s.chars().take(64).collect() };
    let request = serde_json::json!({"id": short(&sid), "file": short(&file)});
    if !who.role.may_control() {
        let msg = format!(
            "{} is signed in as a viewer: only a clinician may export a session",
            who.user
        );
        audit("forbidden", request, Some(msg.clone())).await;
        return Err(err(StatusCode::FORBIDDEN, msg));
    }
    let opened = async {
        let id = live_chair(&state, &chair)?;
        drives::check_id(&sid).map_err(drive_err)?;
        let kind = drives::parse_file(&file).map_err(drive_err)?;
        let stream = FileStream::open(
            &state.0.bus,
            &id,
            &sid,
            kind,
            state.0.config.session_chunk_bytes,
        )
        .await
        .map_err(drive_err)?;
        Ok::<_, ApiError>((id, kind, stream))
    }
    .await;
    let (id, kind, stream) = match opened {
        Ok(o) => o,
        Err(e) => {
            audit("failed", request, Some(e.1.clone())).await;
            return Err(e);
        }
    };
    let total = stream.total();
    let request = serde_json::json!({"id": sid, "file": kind.as_str(), "bytes": total});
    audit("accepted", request, None).await;
    let content_type = match kind {
        wheelchair_schemas::sessions::SessionFile::Jsonl => "application/x-ndjson",
        wheelchair_schemas::sessions::SessionFile::Rrd => "application/octet-stream",
    };
    let name = format!("{id}-{sid}.{}", kind.as_str());
    Ok((
        [
            (header::CONTENT_TYPE, content_type.to_string()),
            (header::CONTENT_LENGTH, total.to_string()),
            (
                header::CONTENT_DISPOSITION,
                format!("attachment; filename=\"{name}\""),
            ),
        ],
        axum::body::Body::from_stream(stream.into_stream()),
    )
        .into_response())
}

async fn websocket(
    State(state): State<AppState>,
    session: Session,
    headers: HeaderMap,
    ws: WebSocketUpgrade,
) -> Result<Response, ApiError> {
    check_origin(&state, &headers)?;
    let who = identity(&state, &session)
        .await?
        .ok_or_else(|| err(StatusCode::UNAUTHORIZED, "not signed in"))?;
    let ended = state
        .0
        .sessions
        .watch(&who.sid)
        .ok_or_else(|| err(StatusCode::UNAUTHORIZED, "not signed in"))?;
    Ok(ws.on_upgrade(move |socket| client(socket, state, who, ended)))
}

#[derive(Debug, Deserialize)]
struct ClientMsg {
    watch: Option<String>,
}

/// Other chairs' state reaches a browser at most this often (for the chair list).
const OTHER_STATE_PERIOD: Duration = Duration::from_millis(250);

/// One browser: the chair list twice a second, everything of the watched chair, the state of
/// the others (throttled).
async fn client(
    mut socket: WebSocket,
    state: AppState,
    who: Identity,
    mut ended: tokio::sync::watch::Receiver<Option<crate::sessions::Ended>>,
) {
    let mut frames = state.0.bus.subscribe();
    let hello = serde_json::json!({"type": "hello", "user": who.user, "role": who.role});
    if socket
        .send(Message::Text(hello.to_string().into()))
        .await
        .is_err()
    {
        return;
    }
    let mut watched: Option<String> = None;
    let mut last_other: std::collections::HashMap<Arc<str>, tokio::time::Instant> =
        std::collections::HashMap::new();
    let mut list = tokio::time::interval(Duration::from_millis(500));
    loop {
        tokio::select! {
            // the session ended (signed out, expired): close with the reason, now
            _ = ended.changed() => {
                let reason = (*ended.borrow()).map_or("signed out", |e| e.reason());
                let close = axum::extract::ws::CloseFrame {
                    code: CLOSE_SIGNED_OUT,
                    reason: reason.into(),
                };
                let _ = socket.send(Message::Close(Some(close))).await;
                return;
            }
            frame = frames.recv() => {
                let frame = match frame {
                    Ok(f) => f,
                    Err(RecvError::Lagged(_)) => continue,
                    Err(RecvError::Closed) => return,
                };
                let is_watched = watched.as_deref() == Some(&*frame.chair);
                if !is_watched {
                    if frame.topic != suffix::STATE {
                        continue;
                    }
                    let now = tokio::time::Instant::now();
                    let due = last_other
                        .get(&frame.chair)
                        .is_none_or(|t| now.duration_since(*t) >= OTHER_STATE_PERIOD);
                    if !due {
                        continue;
                    }
                    last_other.insert(Arc::clone(&frame.chair), now);
                }
                if socket.send(Message::Text(frame.text.as_ref().into())).await.is_err() {
                    return;
                }
            }
            incoming = socket.recv() => {
                let text = match incoming {
                    Some(Ok(Message::Text(t))) => t,
                    Some(Ok(Message::Close(_))) | None | Some(Err(_)) => return,
                    Some(Ok(_)) => continue,
                };
                // the page's messages are the user's activity
                if !state.0.sessions.touch(&who.sid, Instant::now()) {
                    continue;
                }
                let Ok(msg) = serde_json::from_str::<ClientMsg>(&text) else { continue };
                if let Some(chair) = msg.watch {
                    for f in state.0.bus.snapshot(&chair) {
                        if socket.send(Message::Text(f.as_ref().into())).await.is_err() {
                            return;
                        }
                    }
                    watched = Some(chair);
                }
            }
            _ = list.tick() => {
                let msg = serde_json::json!({"type": "chairs", "chairs": state.0.bus.chairs()});
                if socket.send(Message::Text(msg.to_string().into())).await.is_err() {
                    return;
                }
            }
        }
    }
}
