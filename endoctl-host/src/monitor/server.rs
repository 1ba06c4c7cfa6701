//! The HTTP side: the page and its files, the canal, the latest status, the event stream and
//! the commands (endpoints in `docs/monitor.md`).

use std::convert::Infallible;
use std::sync::{Arc, OnceLock};
use std::time::Duration;

use axum::Json;
use axum::Router;
use axum::extract::{Path, Query, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{Html, IntoResponse, Response};
use axum::routing::{get, post};
use futures_util::stream::Stream;

use super::{CanalGeometry, FRAME_RATE_HZ, Frame, Live, Token};
use crate::operator::{Command, CommandSender, SendError};

const PAGE_HTML: &str = include_str!("page/index.html");
const PAGE_CSS: &str = include_str!("page/monitor.css");
const PAGE_JS: &str = include_str!("page/monitor.js");

/// The header that may carry the token instead of the query.
pub const TOKEN_HEADER: &str = "x-endoctl-token";

/// What every handler shares.
#[derive(Clone, Debug)]
pub(super) struct App {
    pub live: Live,
    pub token: Token,
    pub commands: Arc<OnceLock<CommandSender>>,
    pub geometry: Arc<CanalGeometry>,
}

/// The routes.
pub(super) fn router(app: App) -> Router {
    Router::new()
        .route("/", get(|| async { Html(PAGE_HTML) }))
        .route(
            "/monitor.css",
            get(|| async {
                (
                    [(header::CONTENT_TYPE, "text/css; charset=utf-8")],
                    PAGE_CSS,
                )
            }),
        )
        .route(
            "/monitor.js",
            get(|| async {
                (
                    [(header::CONTENT_TYPE, "text/javascript; charset=utf-8")],
                    PAGE_JS,
                )
            }),
        )
        .route("/geometry", get(geometry))
        .route("/status", get(status))
        .route("/events", get(events))
        .route("/command/{name}", post(command))
        .with_state(app)
}

async fn geometry(State(app): State<App>) -> Json<CanalGeometry> {
    Json((*app.geometry).clone())
}

async fn status(State(app): State<App>) -> Json<Option<Frame>> {
    Json(app.live.latest().map(|s| Frame::new(&s)))
}

#[derive(serde::Serialize)]
struct Update {
    status: Option<Frame>,
    audit: Vec<super::AuditLine>,
    audit_next: usize,
}

async fn events(State(app): State<App>) -> Sse<impl Stream<Item = Result<Event, Infallible>>> {
    let mut every =
        tokio::time::interval(Duration::from_micros(1_000_000 / u64::from(FRAME_RATE_HZ)));
    every.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let stream = futures_util::stream::unfold(
        (app, every, 0usize, false),
        |(app, mut every, from, done)| async move {
            if done {
                return None;
            }
            every.tick().await;
            // Once the station has gone, one last update and the stream ends (the page
            // shows the connection lost).
            let ended = app.live.ended();
            let (audit, audit_next) = app.live.audit_since(from);
            let update = Update {
                status: app.live.latest().map(|s| Frame::new(&s)),
                audit,
                audit_next,
            };
            let data = serde_json::to_string(&update).unwrap_or_else(|_| "{}".into());
            Some((
                Ok(Event::default().data(data)),
                (app, every, audit_next, ended),
            ))
        },
    );
    Sse::new(stream).keep_alive(KeepAlive::default())
}

#[derive(serde::Deserialize)]
struct TokenQuery {
    token: Option<String>,
}

async fn command(
    State(app): State<App>,
    Path(name): Path<String>,
    Query(q): Query<TokenQuery>,
    headers: HeaderMap,
) -> Response {
    let given = q.token.or_else(|| {
        headers
            .get(TOKEN_HEADER)
            .and_then(|v| v.to_str().ok())
            .map(str::to_owned)
    });
    if !given.is_some_and(|t| app.token.matches(&t)) {
        return (
            StatusCode::FORBIDDEN,
            "read-only: commands need the token the host printed at start\n",
        )
            .into_response();
    }
    let command: Command = match name.parse() {
        Ok(c) => c,
        Err(e) => return (StatusCode::BAD_REQUEST, format!("{e}\n")).into_response(),
    };
    let Some(sender) = app.commands.get() else {
        return (
            StatusCode::SERVICE_UNAVAILABLE,
            "the station is not up yet\n",
        )
            .into_response();
    };
    match sender.send(command) {
        Ok(()) => (StatusCode::OK, format!("{command}\n")).into_response(),
        Err(e @ SendError::Full(_)) => {
            (StatusCode::TOO_MANY_REQUESTS, format!("{e}\n")).into_response()
        }
        Err(e @ SendError::Closed(_)) => (StatusCode::GONE, format!("{e}\n")).into_response(),
    }
}
