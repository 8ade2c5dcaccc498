//! The HTTP side: the page, sign-in, the state-changing API and the WebSocket.
//!
//! Protection, in the order it is checked on every state-changing request: the `Origin`
//! header must be one of the allowed origins; the session must be signed in; the
//! `X-CSRF-Token` header must equal the session's token; the role must be `clinician`. The
//! WebSocket upgrade checks the origin and the session. Each refusal is a JSON
//! `{"ok": false, "error": "..."}` that names the problem, and changes nothing.

use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use axum::body::Bytes;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Path, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use serde::{Deserialize, Serialize};
use tokio::sync::broadcast::error::RecvError;
use tower_sessions::cookie::SameSite;
use tower_sessions::{Expiry, MemoryStore, Session, SessionManagerLayer};
use wheelchair_schemas::bus::{GoalRequest, ModeRequestMsg, StopRequest};
use wheelchair_schemas::keys::{ChairId, suffix};

use crate::audit::{AuditLog, AuditRecord, now_rfc3339};
use crate::bus::Bus;
use crate::config::{Config, Role, verify_password};

const INDEX_HTML: &str = include_str!("../web/index.html");
const APP_JS: &str = include_str!("../web/app.js");
const STYLE_CSS: &str = include_str!("../web/style.css");

/// The header that carries the CSRF token.
pub const CSRF_HEADER: &str = "x-csrf-token";
/// The session cookie's name.
pub const SESSION_COOKIE: &str = "wheelchair_session";

const KEY_USER: &str = "user";

/// Who is signed in, as kept in the session.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Identity {
    pub user: String,
    pub role: Role,
    pub csrf: String,
}

#[derive(Debug)]
struct Inner {
    config: Config,
    bus: Bus,
    audit: AuditLog,
    origins: Vec<String>,
    /// verified against when the user name is unknown, so both failures take as long
    dummy_hash: String,
}

/// What every handler shares.
#[derive(Debug, Clone)]
pub struct AppState(Arc<Inner>);

impl AppState {
    /// `own_origins` are the dashboard's own addresses (e.g. `http://127.0.0.1:8080`),
    /// allowed beside `config.allowed_origins`.
    pub fn new(config: Config, bus: Bus, own_origins: Vec<String>) -> anyhow::Result<Self> {
        let audit = AuditLog::open(&config.audit_log)?;
        let mut origins = config.allowed_origins.clone();
        origins.extend(own_origins);
        let dummy_hash = crate::config::hash_password(&crate::config::random_token(16))?;
        Ok(Self(Arc::new(Inner {
            config,
            bus,
            audit,
            origins,
            dummy_hash,
        })))
    }
}

/// The origins a dashboard bound to `addr` serves itself from.
pub fn own_origins(addr: std::net::SocketAddr) -> Vec<String> {
    let port = addr.port();
    let mut v = vec![format!("http://{addr}")];
    if addr.ip().is_loopback() {
        v.push(format!("http://localhost:{port}"));
    }
    v
}

/// A refusal: status and a message naming the problem.
#[derive(Debug)]
pub struct ApiError(StatusCode, String);

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = serde_json::json!({"ok": false, "error": self.1});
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
        .with_secure(config.secure_cookies)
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
        .route("/api/ws", get(websocket))
        .layer(sessions)
        .layer(axum::middleware::map_response(security_headers))
        .with_state(state)
}

async fn security_headers(mut response: Response) -> Response {
    let h = response.headers_mut();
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

async fn identity(session: &Session) -> Result<Option<Identity>, ApiError> {
    session.get(KEY_USER).await.map_err(session_err)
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
    let who = identity(session)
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
    session: Session,
    headers: HeaderMap,
    body: Bytes,
) -> Result<Response, ApiError> {
    check_origin(&state, &headers)?;
    let body: LoginBody = parse_body(&body)?;
    let user = state.0.config.users.get(&body.user).cloned();
    let hash = user
        .as_ref()
        .map_or(state.0.dummy_hash.clone(), |u| u.password_hash.clone());
    let password = body.password.clone();
    let matches = tokio::task::spawn_blocking(move || verify_password(&password, &hash))
        .await
        .unwrap_or(false);
    let record = |outcome: &str, role: &str| AuditRecord {
        time: now_rfc3339(),
        user: body.user.clone(),
        role: role.into(),
        chair: None,
        action: "login".into(),
        request: serde_json::Value::Null,
        outcome: outcome.into(),
        error: None,
    };
    let Some(user) = user.filter(|_| matches) else {
        state.0.audit.record(&record("refused", ""));
        return Err(err(StatusCode::UNAUTHORIZED, "wrong user name or password"));
    };
    // a new session id at sign-in (no session fixation)
    session.cycle_id().await.map_err(session_err)?;
    let who = Identity {
        user: user.name.clone(),
        role: user.role,
        csrf: crate::config::random_token(32),
    };
    session.insert(KEY_USER, &who).await.map_err(session_err)?;
    state
        .0
        .audit
        .record(&record("accepted", user.role.as_str()));
    Ok(me_reply(&who).into_response())
}

async fn logout(
    State(state): State<AppState>,
    session: Session,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let who = signed_in_change(&state, &session, &headers).await?;
    session.flush().await.map_err(session_err)?;
    state.0.audit.record(&AuditRecord {
        time: now_rfc3339(),
        user: who.user,
        role: who.role.as_str().into(),
        chair: None,
        action: "logout".into(),
        request: serde_json::Value::Null,
        outcome: "accepted".into(),
        error: None,
    });
    Ok(axum::Json(serde_json::json!({"ok": true})).into_response())
}

async fn me(session: Session) -> Result<Response, ApiError> {
    match identity(&session).await? {
        Some(who) => Ok(me_reply(&who).into_response()),
        None => Err(err(StatusCode::UNAUTHORIZED, "not signed in")),
    }
}

async fn chairs(State(state): State<AppState>, session: Session) -> Result<Response, ApiError> {
    identity(&session)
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
        state.0.audit.record(&AuditRecord {
            time: now_rfc3339(),
            user: who.user.clone(),
            role: who.role.as_str().into(),
            chair: Some(chair.clone()),
            action: ctl.into(),
            request,
            outcome: outcome.into(),
            error,
        });
    };
    if !who.role.may_control() {
        let msg = format!(
            "{} is signed in as a viewer: only a clinician may do this",
            who.user
        );
        audit("forbidden", request.unwrap_or_default(), Some(msg.clone()));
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
    match state.0.bus.request(&id, ctl, bytes).await {
        Ok(reply) => {
            let status = if reply.ok {
                audit("accepted", request, None);
                StatusCode::OK
            } else {
                audit("refused", request, reply.error.clone());
                StatusCode::UNPROCESSABLE_ENTITY
            };
            Ok((status, axum::Json(reply)).into_response())
        }
        Err(e) => {
            audit("failed", request, Some(e.clone()));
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

async fn websocket(
    State(state): State<AppState>,
    session: Session,
    headers: HeaderMap,
    ws: WebSocketUpgrade,
) -> Result<Response, ApiError> {
    check_origin(&state, &headers)?;
    let who = identity(&session)
        .await?
        .ok_or_else(|| err(StatusCode::UNAUTHORIZED, "not signed in"))?;
    Ok(ws.on_upgrade(move |socket| client(socket, state, who)))
}

#[derive(Debug, Deserialize)]
struct ClientMsg {
    watch: Option<String>,
}

/// Other chairs' state reaches a browser at most this often (for the chair list).
const OTHER_STATE_PERIOD: Duration = Duration::from_millis(250);

/// One browser: the chair list twice a second, everything of the watched chair, the state of
/// the others (throttled).
async fn client(mut socket: WebSocket, state: AppState, who: Identity) {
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
