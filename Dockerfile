# One image for both services: `waddington serve` (coordinator) and `waddington work` (worker).
FROM rust:1.95-bookworm AS build
WORKDIR /src
# The context keeps .git (not in .dockerignore), so worker/build.rs names the commit in the
# binary; a context without it builds too, its commit "unknown".
COPY . .
RUN cargo build --release --locked --bin waddington

FROM debian:bookworm-slim
RUN apt-get update && apt-get install -y --no-install-recommends curl ca-certificates \
    && rm -rf /var/lib/apt/lists/*
COPY --from=build /src/target/release/waddington /usr/local/bin/waddington
COPY --from=build /src/web /usr/share/waddington/web
ENV RUST_LOG=info
ENTRYPOINT ["waddington"]
