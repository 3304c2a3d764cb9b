openapi: 3.1.0
info:
  title: Waddington coordinator
  version: 0.1.0
  description: |
    The coordinator holds sweeps (curriculum × tactile × object × seed [× lr schedule] trials)
    in SQLite; workers lease trials, train them and stream per-episode metrics back.

    Errors: every 4xx/5xx answer is `application/json` shaped as `Error`
    (`{"code": "...", "message": "...", ...}`); validation errors (422) add `fields`, one entry
    per bad field (at most 100; `fields_total` counts them all), named by JSON path
    (`episodes`, `curricula[1].phases[0].c_r`, `ppo.gamma`). Every JSON body is an object (an
    array or a bare value is a 422 naming `body`). A GET that declares no query parameters
    answers 400 `bad_request` to any, and one that declares some refuses the others.
    A refused request changes nothing.

    Auth: when the coordinator has a worker token, every `/api/leases…` call needs
    `Authorization: Bearer <worker token>`; when it has an admin token, every write of sweeps
    (`POST /api/sweeps`, `…/validate`, `PATCH` and `DELETE /api/sweeps/{id}`, `…/cancel`,
    `…/resume`, `…/seeds`, `…/prune`) and `POST /api/backup` need `Authorization: Bearer <admin token>`. Reads are open
    unless the coordinator has a read token (`--read-token`, `WADDINGTON_READ_TOKEN`): then every
    GET under `/api/` but the workers' needs the read (or admin) token as a bearer token or as the
    cookie `waddington_read=<token>` (what the dashboard sets), and answers 401 without it;
    `/healthz` and the dashboard's files stay open. A coordinator listening on loopback answers
    GETs only for a loopback `Host` (and `Origin`), whatever its tokens (DNS rebinding).
    The coordinator refuses to listen on a non-loopback address unless both tokens are set.

    Lease protocol (worker side):
      1. `POST /api/leases` `{"worker": "host-a", "slot": 0}` → 201 `Lease` (or 204: nothing to do,
         retry after `Retry-After` seconds).
      2. If `checkpoint` is not null, `GET /api/leases/{id}/checkpoint` → the bytes, and resume
         after episode `checkpoint.episode`. Episodes `1..=episodes_stored` are already stored:
         re-sending them is harmless (idempotent) but needless.
      3. Every call on the lease carries the header `X-Lease-Token: <lease.token>`.
      4. `POST /api/leases/{id}/heartbeat` more often than `ttl_s` (e.g. every ttl_s/3).
      5. `POST /api/leases/{id}/episodes` `{"episodes": [EpisodeMetrics, …]}` in batches; each
         (trial, episode) is stored once, whatever is re-sent.
      6. `PUT /api/leases/{id}/checkpoint?episode=N` raw bytes every few episodes.
      7. `POST /api/leases/{id}/complete` once all episodes are stored; or
         `POST /api/leases/{id}/release` when shutting down (back to the queue, no attempt counted);
         or `POST /api/leases/{id}/fail` `{"reason": "..."}` when the trial cannot run (attempt counted).
      A lease that is no longer current (expired — possibly re-leased —, released, completed, or
      its sweep cancelled) answers 409 `lease_not_current` to every call: the worker drops the
      trial. An expired lease puts its trial back in the queue with one more attempt; after
      `max_attempts` (default 3) failed attempts the trial is failed with the reason.
servers:
  - url: http://127.0.0.1:8080
tags:
  - {name: sweeps, description: 'Create, watch, change, extend, cancel, export and import sweeps'}
  - {name: results, description: 'What a sweep found: episode rows as CSV, the summary, the claims, figures'}
  - {name: trials, description: 'One trial: its spec, rows, replays and policy'}
  - {name: leases, description: 'The worker protocol (the worker token)'}
  - {name: service, description: 'Health, vocabulary, workers, live events, backup'}
paths:
  /healthz:
    get:
      operationId: health
      tags: [service]
      summary: Liveness and database check.
      responses:
        '200':
          description: OK
          content:
            application/json:
              schema:
                type: object
                required: [ok, version, protocol, oldest_worker_protocol]
                properties:
                  ok: {type: boolean}
                  version: {type: string, description: the coordinator's build (crate version)}
                  protocol: {type: integer, description: the lease protocol this build speaks (experiment::protocol::PROTOCOL_VERSION)}
                  oldest_worker_protocol: {type: integer, description: the oldest worker protocol it still leases to}
        '500': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /api/vocabulary:
    get:
      operationId: get_vocabulary
      tags: [service]
      summary: The study's names, colours and presets, as the dashboard and the figures show them.
      description: |
        The curricula C1–C5, tactile modes, objects and learning-rate schedules with their
        display names and the figures' colours, the lift band's colour, the colours of a user's
        own curricula, and each preset's values as the new-sweep form shows them. Constants of
        the coordinator's build: the dashboard defines none of these itself.
      responses:
        '401': {$ref: '#/components/responses/Error', description: 'with a read token set (WADDINGTON_READ_TOKEN): no read or admin token as bearer or waddington_read cookie'}
        '200':
          description: The vocabulary
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Vocabulary'}
        '403': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /api/sweeps:
    get:
      operationId: list_sweeps
      tags: [sweeps]
      summary: Every sweep, newest first, with its status; optionally only those in one state and/or with one tag.
      parameters:
        - {name: state, in: query, required: false, schema: {type: string, enum: [queued, running, done, failed, cancelled]}, description: 'only sweeps in this state (another value: 422 naming state)'}
        - {name: tag, in: query, required: false, schema: {type: string}, description: only sweeps with this tag}
      responses:
        '400': {$ref: '#/components/responses/Error', description: 'a query parameter other than state and tag'}
        '422': {$ref: '#/components/responses/Error', description: 'an unknown state'}
        '401': {$ref: '#/components/responses/Error', description: 'with a read token set (WADDINGTON_READ_TOKEN): no read or admin token as bearer or waddington_read cookie'}
        '200':
          description: Sweeps
          content:
            application/json:
              schema:
                type: object
                properties:
                  sweeps:
                    type: array
                    items: {$ref: '#/components/schemas/SweepStatus'}
        '403': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
    post:
      operationId: create_sweep
      tags: [sweeps]
      summary: Create a sweep from a definition; expands it into trials.
      security: [{admin: []}]
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/SweepDefinition'}
            examples:
              tiny:
                value: {"name": "tiny", "curricula": ["C1", "C3"], "tactile": ["none", "3d"], "objects": ["O1"], "seeds": 2, "episodes": 6, "steps_per_episode": 50, "lr_schedule": "piecewise"}
      responses:
        '201':
          description: Created
          content:
            application/json:
              schema:
                type: object
                required: [id, name, trials, episodes_total]
                properties:
                  id: {type: integer}
                  name: {type: string}
                  trials: {type: integer, description: number of trials created}
                  episodes_total: {type: integer}
                  episodes_simulated: {type: integer, description: 'episodes the trials simulate: episodes_total less the first phases that forked trials share'}
                  definition: {$ref: '#/components/schemas/ResolvedSweep'}
        '400': {$ref: '#/components/responses/Error'}
        '401': {$ref: '#/components/responses/Error'}
        '413': {$ref: '#/components/responses/Error'}
        '415': {$ref: '#/components/responses/Error'}
        '422': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /api/sweeps/import:
    post:
      operationId: import_sweep
      tags: [sweeps]
      summary: Store an archive (`GET /api/sweeps/{id}/archive`) as a new sweep (`waddington sweep import`).
      description: |
        The body is the archive's bytes. It is spooled to a temporary file beside the database (at
        most `serve --max-archive-bytes`, 16 GiB by default), checked whole — format and
        database schema no newer than this coordinator's, its SHA-256 and counts, every table,
        column and value type, every reference to a trial inside it, its definition and trial
        specs — and only then stored, in one transaction: a refused archive stores nothing. The
        sweep and its trials get new ids (never one a deleted sweep had; `trials` maps them);
        trials that were running are queued again (`requeued`) and resume from their archived
        checkpoints. A done sweep whose hypotheses are open at a look gets its next seeds, as
        after any look. The 30 s request timeout does not apply.
      security: [{admin: []}]
      requestBody:
        required: true
        content:
          application/gzip:
            schema: {type: string, contentEncoding: binary}
          application/octet-stream:
            schema: {type: string, contentEncoding: binary}
      responses:
        '201':
          description: The new sweep
          content:
            application/json:
              schema:
                type: object
                required: [id, name, from, bytes, rows, unfinished, requeued, trials]
                properties:
                  id: {type: integer, description: the new sweep's id}
                  name: {type: string}
                  from:
                    type: object
                    required: [sweep_id, coordinator, exported_at, format, schema]
                    properties:
                      sweep_id: {type: integer, description: its id on the exporting coordinator}
                      coordinator: {type: string, description: the exporting coordinator's version}
                      exported_at: {type: number, description: unix seconds}
                      format: {type: integer}
                      schema: {type: integer, description: the exporting database's latest migration}
                  bytes: {type: integer, description: the archive's size}
                  rows: {type: object, additionalProperties: {type: integer}, description: rows stored per table}
                  unfinished: {type: integer, description: trials queued or running in the archive; they run here}
                  requeued: {type: integer, description: of those, the ones that were running}
                  trials:
                    type: array
                    items:
                      type: object
                      required: [from, id]
                      properties:
                        from: {type: integer, description: the trial's id in the archive}
                        id: {type: integer, description: its id here}
        '401': {$ref: '#/components/responses/Error', description: 'with an admin token set: no or another bearer token'}
        '403': {$ref: '#/components/responses/Error', description: 'without an admin token: a request with neither Content-Type application/json nor X-Requested-With (a cross-site form), or from a host that is not this machine'}
        '413': {$ref: '#/components/responses/Error', description: larger than --max-archive-bytes}
        '415': {$ref: '#/components/responses/Error', description: 'a Content-Type other than application/gzip, application/x-gzip or application/octet-stream'}
        '422': {$ref: '#/components/responses/Error', description: 'field `archive`: not an archive, cut short, changed after it was written, of a newer format or schema, or inconsistent; the message says which'}
        '500': {$ref: '#/components/responses/Error'}
  /api/sweeps/validate:
    post:
      operationId: validate_sweep
      tags: [sweeps]
      summary: Check a sweep definition and report what it would cost, storing nothing.
      description: |
        The same checks and errors as creating it (400 for malformed JSON or repeated keys, 422
        naming every bad field). The answer lists its trials in queue order with the trial each
        forks from, the episodes and samples it would simulate, and the core-hours at
        `samples_per_core_s`, the rate measured for real trials (docs/benchmarks.md).
      security: [{admin: []}]
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/SweepDefinition'}
      responses:
        '200':
          description: The definition is valid.
          content:
            application/json:
              schema:
                type: object
                required: [valid, name, trials, episodes_total, episodes_simulated, samples_total, samples_simulated, samples_per_core_s, core_hours, trial_list, trial_list_truncated, definition]
                properties:
                  valid: {const: true}
                  name: {type: string}
                  trials: {type: integer, minimum: 0}
                  episodes_total: {type: integer, minimum: 0}
                  episodes_simulated: {type: integer, minimum: 0}
                  samples_total: {type: integer, minimum: 0}
                  samples_simulated: {type: integer, minimum: 0}
                  samples_per_core_s: {type: number}
                  core_hours: {type: number, minimum: 0}
                  trial_list:
                    type: array
                    description: at most 10,000, in queue order
                    items:
                      type: object
                      required: [idx, variant, curriculum, tactile, object, seed, lr_schedule, fork]
                      properties:
                        idx: {type: integer}
                        variant: {type: string}
                        curriculum: {type: string}
                        tactile: {type: string}
                        object: {type: string}
                        seed: {type: integer}
                        lr_schedule: {type: string}
                        fork:
                          type: [object, 'null']
                          properties:
                            parent_idx: {type: integer}
                            episode: {type: integer}
                        started_from:
                          type: [object, 'null']
                          description: with start_from, the trial of the other sweep this one would start from
                          properties:
                            trial: {type: integer}
                            episode: {type: integer}
                  trial_list_truncated: {type: boolean}
                  design:
                    type: [object, 'null']
                    description: 'with hypotheses: their count, α, correction, spending, futility threshold, each look''s seeds per cell, information fraction and boundary (z and nominal two-sided p at the full α), the most seeds per cell and trials the sweep may grow to'
                    properties:
                      hypotheses: {type: integer}
                      alpha: {type: number}
                      correction: {type: string}
                      spending: {type: string}
                      futility_below: {type: number}
                      looks:
                        type: array
                        items:
                          type: object
                          properties:
                            seeds_per_cell: {type: integer}
                            information: {type: number}
                            boundary_z: {type: number}
                            boundary_p: {type: number}
                      max_seeds_per_cell: {type: integer}
                      trials_at_most: {type: integer}
                  definition: {$ref: '#/components/schemas/ResolvedSweep'}
        '400': {$ref: '#/components/responses/Error'}
        '401': {$ref: '#/components/responses/Error'}
        '413': {$ref: '#/components/responses/Error'}
        '415': {$ref: '#/components/responses/Error'}
        '422': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /api/sweeps/{id}:
    get:
      operationId: get_sweep
      tags: [sweeps]
      summary: One sweep's status.
      parameters: [{$ref: '#/components/parameters/SweepId'}]
      responses:
        '401': {$ref: '#/components/responses/Error', description: 'with a read token set (WADDINGTON_READ_TOKEN): no read or admin token as bearer or waddington_read cookie'}
        '200':
          description: Status
          content:
            application/json:
              schema: {$ref: '#/components/schemas/SweepStatus'}
        '400': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
    patch:
      operationId: update_sweep
      tags: [sweeps]
      summary: Set a sweep's tags and/or note (a field left out stays as it is).
      description: Tags replace the old ones. Without an admin token set, the call needs an `X-Requested-With` header (403 otherwise), as cancel does. A refused body changes nothing.
      security: [{admin: []}]
      parameters: [{$ref: '#/components/parameters/SweepId'}]
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/Labels'}
      responses:
        '200':
          description: The sweep's status with its new labels.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/SweepStatus'}
        '400': {$ref: '#/components/responses/Error'}
        '401': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '413': {$ref: '#/components/responses/Error'}
        '415': {$ref: '#/components/responses/Error'}
        '422': {$ref: '#/components/responses/Error', description: 'a bad tag (field tags[i]), too many tags, or a bad note'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
    delete:
      operationId: delete_sweep
      tags: [sweeps]
      summary: Delete a sweep that is done, failed or cancelled, with its trials, rows, checkpoints and replays.
      description: An open sweep (queued or running) answers 409; cancel it first. Without an admin token set, the call needs an `X-Requested-With` header (403 otherwise), as cancel does. SQLite reuses the freed pages.
      security: [{admin: []}]
      parameters: [{$ref: '#/components/parameters/SweepId'}]
      responses:
        '200':
          description: What was deleted.
          content:
            application/json:
              schema:
                type: object
                required: [deleted, trials, episodes]
                properties:
                  deleted: {type: integer, description: the sweep's id}
                  trials: {type: integer, minimum: 0}
                  episodes: {type: integer, minimum: 0, description: episode rows deleted}
        '400': {$ref: '#/components/responses/Error'}
        '401': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /api/sweeps/{id}/resume:
    post:
      operationId: resume_sweep
      tags: [sweeps]
      summary: Requeue a sweep's cancelled and failed trials (attempts reset; each resumes from its latest checkpoint).
      description: The sweep is open again. 409 when it has no cancelled or failed trial. A trial a worker refused stays refused by that worker.
      security: [{admin: []}]
      parameters: [{$ref: '#/components/parameters/SweepId'}]
      responses:
        '200':
          description: How many trials were requeued, and the sweep's status.
          content:
            application/json:
              schema:
                type: object
                required: [requeued, sweep]
                properties:
                  requeued: {type: integer, minimum: 1}
                  sweep: {$ref: '#/components/schemas/SweepStatus'}
        '400': {$ref: '#/components/responses/Error'}
        '401': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /api/sweeps/{id}/cancel:
    post:
      operationId: cancel_sweep
      tags: [sweeps]
      summary: Cancel a sweep. Queued and running trials become cancelled; their leases stop being current.
      security: [{admin: []}]
      parameters: [{$ref: '#/components/parameters/SweepId'}]
      responses:
        '200':
          description: The sweep's status after cancelling.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/SweepStatus'}
        '401': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
        '400': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /api/sweeps/{id}/seeds:
    post:
      operationId: add_seeds
      tags: [sweeps]
      summary: Add seeds to a sweep that is not cancelled; their trials join its queue (forks planned among them as at creation).
      description: '`seeds` is a list of new seeds, or a count of seeds after the sweep''s largest. A seed already in the sweep, a repeated seed, or a sweep past 10,000 trials is a 422 naming `seeds`; a cancelled sweep answers 409 (resume it first), as does a sweep that registers hypotheses (its looks add its seeds). A finished sweep is open again.'
      security: [{admin: []}]
      parameters: [{$ref: '#/components/parameters/SweepId'}]
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [seeds]
              additionalProperties: false
              properties:
                seeds:
                  oneOf:
                    - {type: integer, minimum: 1, maximum: 10000}
                    - {type: array, minItems: 1, maxItems: 10000, items: {type: integer, minimum: 1, maximum: 1099511627776}}
      responses:
        '200':
          description: The trials added, the seeds, and the sweep's status.
          content:
            application/json:
              schema:
                type: object
                required: [added, seeds, sweep]
                properties:
                  added: {type: integer, minimum: 0}
                  seeds: {type: array, items: {type: integer}}
                  sweep: {$ref: '#/components/schemas/SweepStatus'}
        '400': {$ref: '#/components/responses/Error'}
        '401': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
        '413': {$ref: '#/components/responses/Error'}
        '415': {$ref: '#/components/responses/Error'}
        '422': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /api/sweeps/{id}/prune:
    post:
      operationId: prune_sweep
      tags: [sweeps]
      summary: Delete the checkpoints of the sweep's done trials.
      description: |
        A done trial is never resumed, and its final policy is kept with its last replay, so
        its checkpoint (≈ 133 kB at 1,000 steps per episode) is storage the study no longer
        needs. Queued and running trials keep theirs, and so do failed and cancelled ones,
        which `resume` requeues from their checkpoints. Idempotent. SQLite reuses the freed pages;
        `VACUUM` with the coordinator stopped shrinks the file.
      security: [{admin: []}]
      parameters: [{$ref: '#/components/parameters/SweepId'}]
      responses:
        '200':
          description: What was deleted.
          content:
            application/json:
              schema:
                type: object
                required: [sweep_id, checkpoints_deleted, bytes_freed]
                properties:
                  sweep_id: {type: integer}
                  checkpoints_deleted: {type: integer, minimum: 0}
                  bytes_freed: {type: integer, minimum: 0}
        '401': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '400': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /api/sweeps/{id}/trials:
    get:
      operationId: list_trials
      tags: [sweeps]
      summary: The sweep's trials with factors, state, attempts, worker, last episode, latest metrics.
      parameters: [{$ref: '#/components/parameters/SweepId'}]
      responses:
        '401': {$ref: '#/components/responses/Error', description: 'with a read token set (WADDINGTON_READ_TOKEN): no read or admin token as bearer or waddington_read cookie'}
        '200':
          description: Trials
          content:
            application/json:
              schema:
                type: object
                properties:
                  trials:
                    type: array
                    items: {$ref: '#/components/schemas/Trial'}
        '404': {$ref: '#/components/responses/Error'}
        '400': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /api/sweeps/{id}/episodes.csv:
    get:
      operationId: get_episodes_csv
      tags: [results]
      summary: Every stored episode row of the sweep with its trial's factors (streamed CSV).
      description: |
        Header: `trial_id,curriculum,tactile,object,seed,episode,lr_schedule,variant,` then the rest of
        `EpisodeMetrics::COLUMNS` (`c_r,c_l,lr_mult,cumulative_reward,…,clip_frac,minibatch_steps`).
        Rows ordered by trial id, then episode. Filters keep the trials that match every one given;
        a filter no trial of the sweep matches is a 422 naming it and the values the sweep has.

        One snapshot: the trials are listed when the request arrives, and each trial's rows are
        sent up to the last episode it had stored then, so rows stored while the body streams are
        left out of every trial alike. The body is chunked; it ends with its last (empty) chunk
        only when every row of that listing was sent. When that cannot be done — the sweep was
        deleted while it streamed, a read failed, the client took no data for 60 s — the
        coordinator closes the connection without the last chunk: an incomplete body is a failed
        download, never a shorter file (clients report it as an error: curl exits 18, ureq and
        browsers fail the read).

        With `Accept-Encoding: gzip` the body is gzip (`Content-Encoding: gzip`, `Vary:
        accept-encoding`), about 30 % of the CSV's size; a compressed body cut off is cut off
        the same way (and its gzip stream lacks its end). `…/trials`, `…/summary`,
        `…/figures/{name}` and `/api/trials/{id}/episodes` are compressed the same way for a
        client that asks; the event stream, checkpoints, policies and backups never are.
      parameters:
        - {$ref: '#/components/parameters/SweepId'}
        - {name: trial, in: query, required: false, schema: {type: integer}, description: one trial's rows}
        - {name: variant, in: query, required: false, schema: {type: string}}
        - {name: curriculum, in: query, required: false, schema: {type: string}}
        - {name: tactile, in: query, required: false, schema: {type: string}}
        - {name: object, in: query, required: false, schema: {type: string}}
        - {name: seed, in: query, required: false, schema: {type: integer}}
        - {name: lr_schedule, in: query, required: false, schema: {type: string}}
      responses:
        '401': {$ref: '#/components/responses/Error', description: 'with a read token set (WADDINGTON_READ_TOKEN): no read or admin token as bearer or waddington_read cookie'}
        '200':
          description: CSV, whole only when the chunked body ends with its last chunk (see above)
          headers:
            Content-Encoding:
              description: '`gzip` when the request accepted it (`Accept-Encoding: gzip`); absent otherwise'
              schema: {type: string, enum: [gzip]}
          content:
            text/csv:
              schema: {type: string}
        '404': {$ref: '#/components/responses/Error'}
        '422': {$ref: '#/components/responses/Error', description: a filter no trial of the sweep matches}
        '400': {$ref: '#/components/responses/Error', description: an unknown query parameter or a malformed value}
        '403': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /api/sweeps/{id}/summary:
    get:
      operationId: get_summary
      tags: [results]
      summary: Waddington trajectories (specification §6), final per-trial points and tests of curriculum.
      description: |
        For each object × tactile × curriculum × lr schedule group, at checkpoint episodes
        (`every`; by default about an eighth of the trial on the stored point grid — 250 for the
        paper's 2,000 episodes; always plus the last episode),
        the mean, sd, count and 95% CI over trials of lift success (%), mean lift (mm), completed
        rotations (negatives clipped to 0, as in the figures) and cumulative reward. A trial
        contributes to a checkpoint once it has reached it. Read from a per-trial checkpoint
        table written at ingestion (every episodes/40-th episode and the last), so it answers
        fast at paper scale; an `every` off that grid is computed from the episode rows (slower).
        An `every` above the trial's length gives the last episode only; 0 or above 100,000
        is a 422 naming `every`.
      parameters:
        - {$ref: '#/components/parameters/SweepId'}
        - name: every
          in: query
          required: false
          schema: {type: integer, minimum: 1, maximum: 100000}
      responses:
        '401': {$ref: '#/components/responses/Error', description: 'with a read token set (WADDINGTON_READ_TOKEN): no read or admin token as bearer or waddington_read cookie'}
        '200':
          description: Summary
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Summary'}
        '400': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '422': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /api/sweeps/{id}/claims:
    get:
      operationId: get_claims
      tags: [results]
      summary: The registered hypotheses' claims, computed from the finished trials' rows (docs/statistics.md).
      description: |
        Per hypothesis: the verdict (holds, opposite, equivalent, not_equivalent, futile,
        undecided), the look that decided it, n (seeds per cell), effect and interval, p and the
        Holm-adjusted p, z and the boundary it was held against, the conditional power and the
        seeds for 80 % power; every look's test; the design's looks and their boundaries; what the
        next look adds. Between looks the figures of open hypotheses are interim (`interim`). 409
        when the sweep registers no hypotheses; 404 when there is no such sweep.
      parameters:
        - {$ref: '#/components/parameters/SweepId'}
      responses:
        '200':
          description: Claims
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Claims'}
        '400': {$ref: '#/components/responses/Error'}
        '401': {$ref: '#/components/responses/Error', description: 'with a read token set (WADDINGTON_READ_TOKEN): no read or admin token as bearer or waddington_read cookie'}
        '403': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
        '422': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /api/sweeps/{id}/claims.md:
    get:
      operationId: get_claims_markdown
      tags: [results]
      summary: The same claims as a Markdown table, one row per hypothesis.
      parameters:
        - {$ref: '#/components/parameters/SweepId'}
      responses:
        '200':
          description: Markdown
          content:
            text/markdown:
              schema: {type: string}
        '400': {$ref: '#/components/responses/Error'}
        '401': {$ref: '#/components/responses/Error', description: 'with a read token set (WADDINGTON_READ_TOKEN): no read or admin token as bearer or waddington_read cookie'}
        '403': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
        '422': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /api/sweeps/{id}/archive:
    get:
      operationId: export_sweep
      tags: [sweeps]
      summary: The whole sweep as one portable file, for `POST /api/sweeps/import` on another coordinator (`waddington sweep export`).
      description: |
        Everything stored for the sweep: its definition (with its hypotheses' registration),
        trials, every episode row, summary points, builds, evaluation replays and policies, and
        the latest checkpoint of each trial not done. Read in one read transaction (one snapshot:
        rows written meanwhile are in it for every trial or for none) into a temporary file beside
        the database, then sent with its `Content-Length`, so an answer shorter than announced
        is a failed download. The file is gzip of JSON lines: a header (`archive`, `format`,
        `schema`, `coordinator`, `exported_at`, `sweep_id`, `name`), one line per block of rows
        (`table`, `columns`, `rows`; reals bit for bit, blobs as `{"base64": …}`), and an end
        line with the count of lines and rows per table and the SHA-256 of every line before it
        (also sent as `X-Waddington-Archive-SHA256`). The 30 s request timeout does not apply.
      parameters:
        - {$ref: '#/components/parameters/SweepId'}
      responses:
        '200':
          description: The archive
          headers:
            Content-Length: {schema: {type: integer}, description: the archive's size in bytes}
            X-Waddington-Archive-SHA256: {schema: {type: string}, description: the SHA-256 its end line records}
          content:
            application/gzip:
              schema: {type: string, format: binary}
        '400': {$ref: '#/components/responses/Error'}
        '401': {$ref: '#/components/responses/Error', description: 'with a read token set (WADDINGTON_READ_TOKEN): no read or admin token as bearer or waddington_read cookie'}
        '403': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /api/sweeps/{id}/figures/{name}:
    get:
      operationId: get_figure
      tags: [results]
      summary: One of the paper's figures, the hold-vs-juggle plane, or the reliable aggregates, as SVG. `name` is `waddington.svg`, `joint.svg`, `reward-boxplots.svg`, `violins.svg`, `scheduler.svg`, `hold.svg` (final lift success vs grasp per trial; 409 until some final has a measured grasp) or `reliable.svg` (interquartile mean of final lift success and rotations per curriculum with 95 % bootstrap intervals; 409 until a trial has finished).
      parameters:
        - {$ref: '#/components/parameters/SweepId'}
        - name: name
          in: path
          required: true
          schema: {type: string}
        - name: variant
          in: query
          required: false
          description: which variant of a sweep with variants to draw (default the first in queue order)
          schema: {type: string}
      responses:
        '401': {$ref: '#/components/responses/Error', description: 'with a read token set (WADDINGTON_READ_TOKEN): no read or admin token as bearer or waddington_read cookie'}
        '200':
          description: SVG
          content:
            image/svg+xml:
              schema: {type: string, format: binary, description: an SVG document (UTF-8)}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
        '422': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '400': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /api/trials/{id}:
    get:
      operationId: get_trial
      tags: [trials]
      summary: One trial, with its full spec.
      parameters: [{$ref: '#/components/parameters/TrialId'}]
      responses:
        '401': {$ref: '#/components/responses/Error', description: 'with a read token set (WADDINGTON_READ_TOKEN): no read or admin token as bearer or waddington_read cookie'}
        '200':
          description: Trial
          content:
            application/json:
              schema:
                allOf:
                  - {$ref: '#/components/schemas/Trial'}
                  - type: object
                    properties:
                      spec: {$ref: '#/components/schemas/TrialSpec'}
                      fail_reason: {type: [string, 'null']}
                      checkpoint_episode: {type: [integer, 'null']}
                      switch_episodes: {type: array, items: {type: integer}, description: 'episodes done at each curriculum switch the trial has made so far (an adaptive phase''s replayed over its rows with the worker''s rule; the CSV''s c_r, c_l change on the next row)'}
                      train_command: {type: string, description: 'the `waddington train …` line (POSIX-shell quoted) that runs this trial again locally and writes the same rows bit for bit on the same build: the profile, then only the world and PPO fields that differ from it, a custom curriculum or ball as JSON'}
                      builds:
                        type: array
                        description: 'the builds of the workers that stored the trial''s episode rows (each lease''s, from its claim''s `X-Waddington-Build`), in the order they began storing: one for a trial run by one build, two when another build resumed it; a branch (`fork_parent`, `started_from`) lists first the builds of the rows it copied. Empty before any row is stored. Rows stored before builds were recorded, or by a worker that sent no header, count as a build with neither field'
                        items:
                          type: object
                          required: [version, commit]
                          properties:
                            version: {type: [string, 'null'], description: 'the worker''s version (`0.1.0`); null when unknown'}
                            commit: {type: [string, 'null'], description: 'the git commit the worker was built from (40 hex digits, `-dirty` when a tracked source file differed from it); null when unknown: built without git, or a worker from before commits were sent (its header is the version alone)'}
                    required: [spec, switch_episodes, train_command, builds]
        '404': {$ref: '#/components/responses/Error'}
        '400': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /api/trials/{id}/episodes:
    get:
      operationId: get_trial_episodes
      tags: [trials]
      summary: Every stored episode of one trial, in order.
      parameters: [{$ref: '#/components/parameters/TrialId'}]
      responses:
        '401': {$ref: '#/components/responses/Error', description: 'with a read token set (WADDINGTON_READ_TOKEN): no read or admin token as bearer or waddington_read cookie'}
        '200':
          description: Episodes
          content:
            application/json:
              schema:
                type: object
                properties:
                  trial_id: {type: integer}
                  episodes:
                    type: array
                    items: {$ref: '#/components/schemas/EpisodeMetrics'}
        '404': {$ref: '#/components/responses/Error'}
        '400': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '422': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /api/trials/{id}/replays:
    get:
      operationId: list_replays
      tags: [trials]
      summary: The trial's evaluation replays (one every `replay_every` episodes and one at the end), by episode.
      parameters: [{$ref: '#/components/parameters/TrialId'}]
      responses:
        '401': {$ref: '#/components/responses/Error', description: 'with a read token set (WADDINGTON_READ_TOKEN): no read or admin token as bearer or waddington_read cookie'}
        '200':
          description: Replays
          content:
            application/json:
              schema:
                type: object
                required: [trial_id, replays]
                properties:
                  trial_id: {type: integer}
                  replays:
                    type: array
                    items: {$ref: '#/components/schemas/ReplayListing'}
        '400': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
  /api/trials/{id}/replays/{episode}:
    get:
      operationId: get_replay
      tags: [trials]
      summary: One replay, the evaluation episode of the policy after `episode` training episodes.
      parameters: [{$ref: '#/components/parameters/TrialId'}, {$ref: '#/components/parameters/ReplayEpisode'}]
      responses:
        '401': {$ref: '#/components/responses/Error', description: 'with a read token set (WADDINGTON_READ_TOKEN): no read or admin token as bearer or waddington_read cookie'}
        '200':
          description: The replay
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Replay'}
        '400': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
  /api/trials/{id}/policy.safetensors:
    get:
      operationId: get_policy
      tags: [trials]
      summary: >-
        The trial's final policy (ppo's safetensors, `waddington sim --controller policy --policy FILE`),
        the one that played its last replay. Header `X-Policy-Episode` gives that episode.
        404 until the worker has uploaded it at the trial's end.
      parameters: [{$ref: '#/components/parameters/TrialId'}]
      responses:
        '401': {$ref: '#/components/responses/Error', description: 'with a read token set (WADDINGTON_READ_TOKEN): no read or admin token as bearer or waddington_read cookie'}
        '200':
          description: Bytes
          content:
            application/octet-stream:
              schema: {type: string, format: binary}
        '400': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
  /api/events:
    get:
      operationId: stream_events
      tags: [service]
      summary: Server-sent events for the dashboard.
      description: |
        `event: sweep` with a `SweepStatus` as data, at most once a second per sweep that changed,
        with its `definition` only when the definition is new or changed (the sweep was created or
        extended by seeds; otherwise keep the one read from GET /api/sweeps/{id});
        `event: trial` with `{"sweep_id", "trial_id", "state", "attempts", "worker"}` when a trial
        changes state; `event: deleted` with `{"sweep_id"}` when a sweep is deleted (no event
        about it follows). A keep-alive comment every 15 s.
      responses:
        '401': {$ref: '#/components/responses/Error', description: 'with a read token set (WADDINGTON_READ_TOKEN): no read or admin token as bearer or waddington_read cookie'}
        '429': {$ref: '#/components/responses/Error', description: 'too_many_streams: this client address holds --max-event-streams-per-client streams already'}
        '200':
          description: Event stream
          content:
            text/event-stream:
              schema:
                description: One event; its `data` is JSON.
                oneOf:
                  - type: object
                    required: [event, data]
                    properties:
                      event: {const: sweep}
                      data: {type: string, contentMediaType: application/json, contentSchema: {$ref: '#/components/schemas/SweepStatus'}}
                  - type: object
                    required: [event, data]
                    properties:
                      event: {const: trial}
                      data:
                        type: string
                        contentMediaType: application/json
                        contentSchema:
                          type: object
                          required: [sweep_id, trial_id, state, attempts]
                          properties:
                            sweep_id: {type: integer}
                            trial_id: {type: integer}
                            state: {type: string, enum: [queued, running, done, failed, cancelled]}
                            attempts: {type: integer}
                            worker: {type: [string, 'null']}
                  - type: object
                    required: [event, data]
                    properties:
                      event: {const: deleted}
                      data:
                        type: string
                        contentMediaType: application/json
                        contentSchema:
                          type: object
                          required: [sweep_id]
                          properties:
                            sweep_id: {type: integer}
        '403': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /api/workers:
    get:
      operationId: list_workers
      tags: [service]
      summary: The workers the coordinator has heard from since it started, and the trials they hold.
      description: |
        A claim (an idle worker claims every few seconds) or a successful lease call naming its
        worker (`X-Waddington-Worker`) is a contact; a worker is `connected` while its latest
        contact (or its lease's latest renewal) is within `window_s`, the lease TTL.
      responses:
        '200':
          description: Most recent contact first.
          content:
            application/json:
              schema:
                type: object
                required: [workers, connected, window_s]
                properties:
                  connected: {type: integer, minimum: 0}
                  window_s: {type: number}
                  workers:
                    type: array
                    items:
                      type: object
                      required: [name, slots, trials, state, connected, last_contact_at, last_contact_s_ago]
                      properties:
                        name: {type: string}
                        slots: {type: array, items: {type: integer}}
                        protocol: {type: [integer, 'null'], description: its lease-protocol version (X-Waddington-Protocol)}
                        build: {type: [string, 'null'], description: 'its build (X-Waddington-Build): `<version>+<commit>`, or the version alone from builds before commits were sent'}
                        trials:
                          type: array
                          items:
                            type: object
                            required: [trial_id, sweep_id]
                            properties:
                              trial_id: {type: integer}
                              sweep_id: {type: integer}
                              slot: {type: [integer, 'null']}
                        state: {type: string, enum: [idle, busy]}
                        connected: {type: boolean}
                        first_contact_at: {type: [number, 'null']}
                        last_contact_at: {type: number}
                        last_contact_s_ago: {type: number, minimum: 0}
        '401': {$ref: '#/components/responses/Error', description: 'with a read token set (WADDINGTON_READ_TOKEN): no read or admin token as bearer or waddington_read cookie'}
        '400': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /api/backup:
    post:
      operationId: backup
      tags: [service]
      summary: A consistent copy of the whole database, made while the coordinator serves (`waddington backup`).
      description: |
        The coordinator writes the copy with SQLite's `VACUUM INTO` to a temporary file beside its
        database (`<db>.backup.tmp`), in one read transaction: workers go on writing while it is
        made, and the copy holds every row committed before it began. The answer is that file,
        streamed with its `Content-Length`; the temporary file is deleted once it has been sent or
        its client has gone. The copy is a whole SQLite database with no `-wal` of its own:
        `waddington serve --db COPY` serves it. One backup at a time: another asked for while one
        is made or sent is answered 409 `conflict`. The 30 s request timeout does not apply to it.
        The request needs no body; one, if sent, is ignored.
      security: [{admin: []}]
      responses:
        '200':
          description: The copy, an SQLite database file (it begins with `SQLite format 3\0`).
          content:
            application/vnd.sqlite3:
              schema: {type: string, format: binary}
        '401': {$ref: '#/components/responses/Error', description: 'with an admin token set: no or another bearer token'}
        '403': {$ref: '#/components/responses/Error', description: 'without an admin token: a request with neither Content-Type application/json nor X-Requested-With (a cross-site form), or from a host that is not this machine'}
        '409': {$ref: '#/components/responses/Error', description: another backup is being made or sent}
        '500': {$ref: '#/components/responses/Error'}
  /api/leases:
    post:
      operationId: claim_lease
      tags: [leases]
      summary: Claim the next queued trial (atomically) for one worker slot.
      description: |
        The worker sends its lease-protocol version in `X-Waddington-Protocol` (no header means
        protocol 1, every build before versions). A version outside `/healthz`'s
        `oldest_worker_protocol`..`protocol` is refused with 409 `protocol_mismatch`, naming both.
        Trials this worker (by name) has refused are skipped.
      security: [{worker: []}]
      parameters:
        - name: X-Waddington-Protocol
          in: header
          required: false
          description: the worker's lease-protocol version; the worker of this build sends 3
          schema: {type: integer, minimum: 0, maximum: 4294967295}
        - name: X-Waddington-Build
          in: header
          required: false
          description: 'the worker''s build, `<version>+<commit>` (`0.1.0+<40 hex digits>`, `-dirty` when its tree differed from the commit, `unknown` for a commit built without git); the version alone from older builds, still accepted. The lease keeps it: the trial''s `builds` (`GET /api/trials/{id}`) are its leases'' that stored rows. At most 128 printable characters; otherwise ignored'
          schema: {type: string}
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [worker, slot]
              additionalProperties: false
              properties:
                worker: {type: string, minLength: 1, maxLength: 128, pattern: '^[^\u0000-\u001f\u007f-\u009f]*[^\s\u0000-\u001f\u007f-\u009f][^\u0000-\u001f\u007f-\u009f]*$', description: 'worker name (e.g. host name): 1 to 128 characters, not all spaces, no control characters'}
                slot: {type: integer, minimum: 0, maximum: 1023}
      responses:
        '201':
          description: A lease
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Lease'}
        '204':
          description: No trial is queued. Header `Retry-After` (seconds).
        '400': {$ref: '#/components/responses/Error'}
        '401': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
        '422': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '413': {$ref: '#/components/responses/Error'}
        '415': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /api/leases/{id}/heartbeat:
    post:
      operationId: heartbeat
      tags: [leases]
      summary: Renew the lease for another `ttl_s` seconds.
      security: [{worker: []}]
      parameters: [{$ref: '#/components/parameters/LeaseId'}, {$ref: '#/components/parameters/LeaseToken'}]
      requestBody:
        required: false
        content:
          application/json:
            schema:
              type: object
              properties:
                episode: {type: integer, minimum: 0, maximum: 4294967295, description: last episode finished by the worker (informational)}
      responses:
        '200':
          description: Renewed
          content:
            application/json:
              schema: {$ref: '#/components/schemas/LeaseRenewal'}
        '401': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
        '400': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '413': {$ref: '#/components/responses/Error'}
        '422': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /api/leases/{id}/episodes:
    post:
      operationId: post_episodes
      tags: [leases]
      summary: Store a batch of episode metrics (idempotent per trial and episode). Also renews the lease.
      security: [{worker: []}]
      parameters: [{$ref: '#/components/parameters/LeaseId'}, {$ref: '#/components/parameters/LeaseToken'}]
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [episodes]
              properties:
                episodes:
                  type: array
                  maxItems: 10000
                  items: {$ref: '#/components/schemas/EpisodeMetrics'}
      responses:
        '200':
          description: Stored
          content:
            application/json:
              schema:
                type: object
                properties:
                  inserted: {type: integer, description: rows new to the database}
                  duplicates: {type: integer, description: rows already stored, ignored}
                  episodes_stored: {type: integer, description: distinct episodes stored for the trial}
        '400': {$ref: '#/components/responses/Error'}
        '401': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
        '413': {$ref: '#/components/responses/Error'}
        '422': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '415': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /api/leases/{id}/checkpoint:
    put:
      operationId: put_checkpoint
      tags: [leases]
      summary: Upload the trial's checkpoint (opaque bytes, `worker::trial::Checkpoint::to_bytes`) after `episode` episodes.
      security: [{worker: []}]
      parameters:
        - {$ref: '#/components/parameters/LeaseId'}
        - {$ref: '#/components/parameters/LeaseToken'}
        - name: episode
          in: query
          required: true
          description: episodes completed when the checkpoint was taken (1..=episodes)
          schema: {type: integer, minimum: 1, maximum: 4294967295}
      requestBody:
        required: true
        content:
          application/octet-stream:
            schema: {type: string, contentEncoding: binary}
      responses:
        '200':
          description: |
            Answered; `stored` says whether it is now the trial's resume point. Not kept
            (`ignored`): `ahead_of_episodes` when some episode up to `episode` is not stored (a
            resume would skip it), `older` when this lease already stored a later one. A
            checkpoint of an earlier lease is replaced whatever its episode.
          content:
            application/json:
              schema:
                type: object
                required: [episode, bytes, stored]
                additionalProperties: false
                properties:
                  episode: {type: integer}
                  bytes: {type: integer}
                  stored: {type: boolean}
                  ignored: {type: string, enum: [older, ahead_of_episodes]}
        '400': {$ref: '#/components/responses/Error'}
        '401': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
        '413': {$ref: '#/components/responses/Error'}
        '422': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
    get:
      operationId: get_checkpoint
      tags: [leases]
      summary: Download the trial's latest checkpoint. Header `X-Checkpoint-Episode` gives its episode.
      security: [{worker: []}]
      parameters: [{$ref: '#/components/parameters/LeaseId'}, {$ref: '#/components/parameters/LeaseToken'}]
      responses:
        '200':
          description: Bytes
          content:
            application/octet-stream:
              schema: {type: string, format: binary}
        '401': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
        '400': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /api/leases/{id}/replays/{episode}:
    put:
      operationId: put_replay
      tags: [leases]
      summary: >-
        Upload the replay of the evaluation episode after `episode` training episodes. Idempotent:
        a re-sent replay replaces the stored one (and keeps its policy).
      security: [{worker: []}]
      parameters:
        - {$ref: '#/components/parameters/LeaseId'}
        - {$ref: '#/components/parameters/ReplayEpisode'}
        - {$ref: '#/components/parameters/LeaseToken'}
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/Replay'}
      responses:
        '200':
          description: Stored
          content:
            application/json:
              schema:
                type: object
                properties:
                  episode: {type: integer}
                  frames: {type: integer}
                  bytes: {type: integer}
        '400': {$ref: '#/components/responses/Error'}
        '401': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
        '413': {$ref: '#/components/responses/Error'}
        '415': {$ref: '#/components/responses/Error'}
        '422': {$ref: '#/components/responses/Error'}
  /api/leases/{id}/replays/{episode}/policy:
    put:
      operationId: put_replay_policy
      tags: [leases]
      summary: >-
        Upload the policy that played the replay of `episode` (ppo's safetensors), the trial's
        last episode (else 422 naming `episode`). The replay must be stored first (else 404); a
        body that is not a safetensors file, whose header is over 1 MiB, or whose `trial_spec`
        metadata names another trial is a 422 naming `body`. The lease is checked before the
        body is read.
      security: [{worker: []}]
      parameters:
        - {$ref: '#/components/parameters/LeaseId'}
        - {$ref: '#/components/parameters/ReplayEpisode'}
        - {$ref: '#/components/parameters/LeaseToken'}
      requestBody:
        required: true
        content:
          application/octet-stream:
            schema: {type: string, contentEncoding: binary}
      responses:
        '200':
          description: Stored
          content:
            application/json:
              schema:
                type: object
                properties:
                  episode: {type: integer}
                  bytes: {type: integer}
        '400': {$ref: '#/components/responses/Error'}
        '401': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
        '413': {$ref: '#/components/responses/Error'}
        '422': {$ref: '#/components/responses/Error'}
  /api/leases/{id}/complete:
    post:
      operationId: complete_lease
      tags: [leases]
      summary: The trial is finished. Refused with 422 `incomplete_trial` while some episode is not stored.
      security: [{worker: []}]
      parameters: [{$ref: '#/components/parameters/LeaseId'}, {$ref: '#/components/parameters/LeaseToken'}]
      responses:
        '200':
          description: Done
          content:
            application/json:
              schema: {$ref: '#/components/schemas/LeaseEnd'}
        '401': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
        '422': {$ref: '#/components/responses/Error'}
        '400': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /api/leases/{id}/release:
    post:
      operationId: release_lease
      tags: [leases]
      summary: Give the trial back (worker shutting down). Back to the queue without counting an attempt.
      security: [{worker: []}]
      parameters: [{$ref: '#/components/parameters/LeaseId'}, {$ref: '#/components/parameters/LeaseToken'}]
      responses:
        '200':
          description: Released
          content:
            application/json:
              schema: {$ref: '#/components/schemas/LeaseEnd'}
        '401': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
        '400': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /api/leases/{id}/fail:
    post:
      operationId: fail_lease
      tags: [leases]
      summary: The trial failed on the worker. Counts an attempt; requeued, or failed after max attempts.
      security: [{worker: []}]
      parameters: [{$ref: '#/components/parameters/LeaseId'}, {$ref: '#/components/parameters/LeaseToken'}]
      requestBody:
        required: false
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              properties:
                reason: {type: string, description: kept to its first 2000 characters}
      responses:
        '200':
          description: Recorded
          content:
            application/json:
              schema: {$ref: '#/components/schemas/LeaseEnd'}
        '401': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
        '400': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '413': {$ref: '#/components/responses/Error'}
        '422': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /api/leases/{id}/refuse:
    post:
      operationId: refuse_lease
      tags: [leases]
      summary: This worker cannot run the trial (its build cannot read the spec). Counts an attempt; requeued for other workers and never leased to this worker again; failed after max attempts, naming every attempt's reason.
      security: [{worker: []}]
      parameters: [{$ref: '#/components/parameters/LeaseId'}, {$ref: '#/components/parameters/LeaseToken'}]
      requestBody:
        required: false
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              properties:
                reason: {type: string, description: kept to its first 2000 characters}
      responses:
        '200':
          description: Recorded
          content:
            application/json:
              schema: {$ref: '#/components/schemas/LeaseEnd'}
        '401': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
        '400': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '413': {$ref: '#/components/responses/Error'}
        '422': {$ref: '#/components/responses/Error'}
        '500': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
components:
  securitySchemes:
    worker: {type: http, scheme: bearer, description: the worker token}
    admin: {type: http, scheme: bearer, description: the admin token}
  parameters:
    SweepId: {name: id, in: path, required: true, schema: {type: integer, minimum: 1, maximum: 9223372036854775807}}
    TrialId: {name: id, in: path, required: true, schema: {type: integer, minimum: 1, maximum: 9223372036854775807}}
    LeaseId: {name: id, in: path, required: true, schema: {type: integer, minimum: 1, maximum: 9223372036854775807}}
    ReplayEpisode: {name: episode, in: path, required: true, description: training episodes done when the policy was taken, schema: {type: integer, minimum: 1, maximum: 100000}}
    LeaseToken:
      name: X-Lease-Token
      in: header
      required: true
      description: the `lease.token` returned with the lease (an empty one is a 400, a wrong one a 409)
      schema: {type: string, minLength: 1}
  responses:
    Error:
      description: An error
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
  schemas:
    Error:
      type: object
      required: [code, message]
      properties:
        code:
          type: string
          description: |
            Stable: `malformed_json` (400), `bad_request` (400), `unauthorized` (401),
            `not_found` (404), `no_route` (404: no such route), `method_not_allowed` (405), `lease_not_current` (409),
            `conflict` (409), `no_data` (409), `protocol_mismatch` (409: a claim from a worker
            protocol this coordinator does not lease to), `payload_too_large` (413),
            `unsupported_media_type` (415), `invalid` (422), `incomplete_trial` (422), `internal` (500),
            `timeout` (503: the request took over 30 s; retry), `busy` (503: too many event
            streams open; retry after `Retry-After`), `too_many_streams` (429: this client
            has the most event streams it may open; close one), `forbidden` (403: only without both
            tokens — a Host or Origin that is not this machine, or a cancel without a JSON body
            or `X-Requested-With`).
        message: {type: string}
        fields:
          type: array
          maxItems: 100
          description: with `invalid`, one entry per bad field, the first 100
          items:
            type: object
            properties:
              field: {type: string}
              message: {type: string}
        fields_total: {type: integer, minimum: 0, description: 'with `invalid`, how many bad fields there are (more than `fields` lists when over 100)'}
        lease_state: {type: string, description: with `lease_not_current`, e.g. expired, released, completed, cancelled}
        episodes_stored: {type: integer, description: with `incomplete_trial`}
        episodes_total: {type: integer, description: with `incomplete_trial`}
        trial_state: {type: string, description: with `incomplete_trial`, the trial after the refused completion (queued or failed)}
        attempts: {type: integer, description: with `incomplete_trial`, the attempts counted, this one included}
        worker_protocol: {type: integer, description: with `protocol_mismatch`, the worker's version (1 when it sent none)}
        coordinator_protocol: {type: integer, description: with `protocol_mismatch`, the coordinator's version}
        oldest_worker_protocol: {type: integer, description: with `protocol_mismatch`, the oldest worker version the coordinator leases to}
    SweepDefinition:
      type: object
      additionalProperties: false
      description: |
        Every field is optional when `preset` is given (the preset's values, overridden by the
        fields present). Without a preset: `name`, `curricula`, `tactile`, `objects`, `seeds` are
        required (a 422 names each one missing); `episodes` defaults to 2000, `steps_per_episode` to 1000, `lr_schedule` to
        piecewise. Limits: ≤ 10,000 trials, ≤ 100,000 episodes per trial, ≤ 100,000 steps,
        ≤ 10^8 episodes in all.
      properties:
        name: {type: string, minLength: 1, maxLength: 100}
        preset: {$ref: '#/components/schemas/Preset'}
        curricula:
          type: array
          minItems: 1
          items:
            oneOf:
              - {$ref: '#/components/schemas/CurriculumPreset'}
              - {$ref: '#/components/schemas/Curriculum'}
        tactile:
          type: array
          items: {$ref: '#/components/schemas/Tactile'}
        objects:
          type: array
          items:
            oneOf:
              - {$ref: '#/components/schemas/BallPreset'}
              - {$ref: '#/components/schemas/ObjectSpec'}
        seeds:
          oneOf:
            - {type: integer, minimum: 1, description: 'n: seeds 1..=n'}
            - {type: array, items: {type: integer, minimum: 1}, description: 'seeds, each 1 or more, none twice'}
        episodes: {type: integer, minimum: 1}
        steps_per_episode: {type: integer, minimum: 1}
        lr_schedule:
          oneOf:
            - {$ref: '#/components/schemas/LrSchedule'}
            - {type: array, items: {$ref: '#/components/schemas/LrSchedule'}}
        profile:
          $ref: '#/components/schemas/Profile'
          description: |
            The study profile: the world and learner every trial starts from (docs/profiles.md).
            `paper` (default) is the paper's text; `authors` the authors' released code as it ran;
            `lift` the paper's world with the authors' link masses and a standard PPO learner.
            Distinct from `preset`, which chooses the factors.
        world:
          $ref: '#/components/schemas/WorldOverrides'
        ppo:
          $ref: '#/components/schemas/PpoOverrides'
        variants:
          type: array
          minItems: 1
          maxItems: 32
          description: |
            Study variants crossed with every other factor like curricula are. Each starts from
            its own profile (or the sweep's) and lays the sweep's `world`/`ppo` overrides, then
            its own, over it. Each variant's name is a CSV column and a grouping of the summary.
          items:
            type: object
            additionalProperties: false
            required: [name]
            properties:
              name: {type: string, minLength: 1, maxLength: 64, description: 'printable; not starting with = + - @'}
              profile: {$ref: '#/components/schemas/Profile'}
              world: {$ref: '#/components/schemas/WorldOverrides'}
              ppo: {$ref: '#/components/schemas/PpoOverrides'}
        checkpoint_every: {type: integer, minimum: 0, description: the worker checkpoints after every this many episodes (default 10)}
        replay_every: {type: integer, minimum: 0, maximum: 100000, description: 'the worker records an evaluation replay (≈ 65 kB at 1,000 steps) after every this many episodes and always at the end; 0 — at the end only (default: episodes / 5, rounded up)'}
        lr_phase_scales:
          type: array
          maxItems: 16
          items: {type: number, minimum: 0, maximum: 10}
          description: per-phase scales of the piecewise LR scheduler (the paper's φ, η, …); missing entries are 1
        tags:
          type: [array, 'null']
          maxItems: 16
          uniqueItems: true
          items: {type: string, pattern: '^[A-Za-z0-9_.:/-]{1,32}$'}
          description: tags to find the sweep by (GET /api/sweeps?tag=), each once; not part of the definition
        note: {type: [string, 'null'], maxLength: 2000, pattern: '^[^\u0000-\u0008\u000b-\u001f\u007f-\u009f]*$', description: 'a note on the sweep (no control characters other than newline and tab; null as if absent); not part of the definition'}
        fork:
          type: boolean
          description: |
            Default true: trials whose first phases are the same computation (same seed, ball, tactile mode,
            world, learner, phases so far and learning-rate multipliers up to the boundary — C3, C4 and C5
            share their first halves) run them once; each later one (a branch) waits for the first (its
            fork parent) to reach the boundary and starts from its checkpoint there, with the parent's rows
            up to there as its own. Rows, CSV, summaries and figures are the same as with false, which runs
            every trial from its first episode.
        start_from:
          $ref: '#/components/schemas/StartFrom'
        hypotheses:
          type: array
          maxItems: 64
          description: |
            Registered hypotheses (docs/statistics.md), stored with the SHA-256 of them and the
            design at creation and never changed afterwards (PATCH, extend and resume cannot).
            Every bad field is a 422 naming it (`hypotheses[3].compare[1].curriculum`).
          items: {$ref: '#/components/schemas/Hypothesis'}
        alpha: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 0.5, description: 'family-wise two-sided α of the hypotheses (default 0.05); only with hypotheses'}
        correction: {type: string, enum: [holm, none], description: 'across the hypotheses (default holm); only with hypotheses'}
        sequential:
          type: object
          additionalProperties: false
          required: [looks]
          description: 'the looks, in seeds per cell (the first = the sweep''s seeds); only with hypotheses. Without it, one look at the sweep''s seeds.'
          properties:
            looks: {type: array, minItems: 1, maxItems: 10, items: {type: integer, minimum: 2}}
            spending: {type: string, enum: [obrien-fleming, pocock], description: 'Lan–DeMets spending function (default obrien-fleming)'}
            futility_below: {type: number, minimum: 0, exclusiveMaximum: 1, description: 'close a hypothesis as futile when its conditional power at the last look is below this (default 0.1)'}
    Cells:
      type: object
      additionalProperties: false
      description: a selection of cells; the factors named are fixed
      properties:
        curriculum: {type: string}
        tactile: {$ref: '#/components/schemas/Tactile'}
        object: {type: string}
        lr_schedule: {$ref: '#/components/schemas/LrSchedule'}
        variant: {type: string}
    Hypothesis:
      type: object
      additionalProperties: false
      required: [id, says, test, metric, expect]
      properties:
        id: {type: string, minLength: 1, maxLength: 40}
        says: {type: string, minLength: 1, maxLength: 500}
        test: {type: string, enum: [anova, two-way-anova, tost, paired-t, wilcoxon, gap-change]}
        metric: {type: string, description: 'an episode-row column (lift_success_pct, rotations, …) or episodes_to_band'}
        episodes: {type: array, minItems: 2, maxItems: 2, items: {type: integer, minimum: 1}, description: 'the window [first, last] whose mean is a trial''s value (default the last 100 episodes)'}
        baseline_episodes: {type: array, minItems: 2, maxItems: 2, items: {type: integer, minimum: 1}, description: 'gap-change only: the window the gap is compared against'}
        clip_below: {type: number, description: 'per-episode values below this count as this (rotations: 0)'}
        compare: {type: array, minItems: 2, maxItems: 2, items: {$ref: '#/components/schemas/Cells'}, description: 'paired tests: cells A and B, each one cell; the effect is A − B'}
        across: {type: string, enum: [curriculum, tactile, object, lr_schedule, variant], description: 'anova: the factor compared'}
        factors: {type: array, minItems: 2, maxItems: 2, items: {type: string, enum: [curriculum, tactile, object, lr_schedule, variant]}, description: 'two-way-anova: effect = partial η² of the first minus the second'}
        within: {$ref: '#/components/schemas/Cells'}
        paired_by: {type: string, enum: [seed]}
        expect: {type: string, enum: [greater, less, differ, equivalent]}
        margin: {type: number, exclusiveMinimum: 0, description: 'tost only, in the metric''s units'}
    Claims:
      type: object
      required: [sweep_id, name, state, design, trials_done, looks, claims, open, looks_reached, decided]
      properties:
        sweep_id: {type: integer}
        name: {type: string}
        state: {type: string}
        registration:
          type: [object, 'null']
          properties:
            sha256: {type: string}
            registered_at: {type: number, description: Unix seconds}
        design: {$ref: '#/components/schemas/Design'}
        trials_done: {type: integer}
        looks:
          type: array
          items:
            type: object
            required: [look, seeds_per_cell, reached, boundary_z, boundary_p]
            properties:
              look: {type: integer}
              seeds_per_cell: {type: integer}
              reached: {type: boolean}
              boundary_z: {type: [number, 'null'], description: 'at the full two-sided α (one hypothesis)'}
              boundary_p: {type: [number, 'null']}
        claims:
          type: array
          items:
            type: object
            required: [id, says, test, metric, expect, cells, verdict, decided_at_look, interim, p_adjusted, looks]
            properties:
              id: {type: string}
              says: {type: string}
              test: {type: string}
              metric: {type: string}
              expect: {type: string}
              cells: {type: array, items: {type: string}}
              verdict: {type: string, enum: [holds, opposite, equivalent, not_equivalent, futile, undecided]}
              decided_at_look: {type: [integer, 'null']}
              interim: {type: boolean, description: 'the figures are of the seeds finished so far, between looks, not a look''s test'}
              n: {type: integer, description: seeds per cell used}
              effect: {type: [number, 'null']}
              interval: {type: [array, 'null'], items: {type: number}}
              interval_level: {type: number}
              p: {type: [number, 'null']}
              p_adjusted: {type: [number, 'null'], description: 'Holm over every hypothesis''s latest p (descriptive; the verdict follows the boundaries)'}
              z: {type: [number, 'null']}
              z_against: {type: [number, 'null']}
              alpha: {type: number, description: the hypothesis's share of α at its latest look}
              boundary_z: {type: [number, 'null']}
              boundary_p: {type: [number, 'null']}
              conditional_power: {type: [number, 'null']}
              seeds_for_80pct_power: {type: [integer, 'null']}
              look: {type: integer}
              pairs: {type: array, items: {$ref: '#/components/schemas/ClaimPair'}, description: 'anova: the Holm-corrected pairwise comparisons'}
              two_way: {$ref: '#/components/schemas/TwoWay'}
              looks: {type: array, items: {$ref: '#/components/schemas/ClaimLook'}, description: 'the hypothesis''s test at each look it was open at'}
        open: {type: integer}
        looks_reached: {type: integer}
        next:
          type: [object, 'null']
          properties:
            look: {type: integer}
            seeds_per_cell: {type: integer}
            cells: {type: array, items: {$ref: '#/components/schemas/Cells'}}
        decided: {type: boolean}
    Design:
      type: object
      description: the sequential design of a sweep's hypotheses
      properties:
        alpha: {type: number, description: two-sided family-wise α}
        correction: {type: string, enum: [holm, none]}
        looks: {type: array, items: {type: integer}, description: seeds per cell at each look}
        spending: {type: string, enum: [obrien-fleming, pocock]}
        futility_below: {type: [number, 'null'], description: 'a hypothesis open at a look is futile when its conditional power at the last look is below this'}
    ClaimPair:
      type: object
      description: one pair of an ANOVA's levels
      properties:
        a: {type: string}
        b: {type: string}
        mean_difference: {type: number, description: mean of a minus mean of b, in the metric's units}
        p: {type: [number, 'null']}
        p_holm: {type: [number, 'null'], description: p after Holm's step-down correction within its family}
    TwoWay:
      type: object
      description: 'two-way ANOVA: the first factor, the second and their interaction'
      properties:
        partial_eta_sq: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
        p: {type: array, items: {type: [number, 'null']}, minItems: 3, maxItems: 3}
    ClaimLook:
      type: object
      description: a hypothesis's test at one look
      properties:
        look: {type: integer}
        alpha: {type: number, description: the hypothesis's share of α at this look}
        boundary_z: {type: [number, 'null']}
        boundary_p: {type: [number, 'null']}
        conditional_power: {type: [number, 'null']}
        n: {type: integer, description: seeds per cell}
        effect: {type: [number, 'null']}
        interval: {type: [array, 'null'], items: {type: number}}
        interval_level: {type: number}
        p: {type: [number, 'null']}
        z: {type: [number, 'null']}
        z_against: {type: [number, 'null']}
        seeds_for_80pct_power: {type: [integer, 'null']}
        pairs: {type: array, items: {$ref: '#/components/schemas/ClaimPair'}}
        two_way: {$ref: '#/components/schemas/TwoWay'}
    WorldOverrides:
      type: object
      description: |
        Any field of the world's configuration (experiment::world::SimConfig) by name, laid over
        the profile's; an unknown key or a bad value is a 422 naming `world.KEY` (or
        `variants[i].world.KEY`). `steps_per_episode` is the sweep's, not the world's.
      properties:
        gravity_m_s2: {type: number}
        friction: {type: number}
        palm_radius_m: {type: number}
        palm_thickness_m: {type: number}
        palm_mass_kg: {type: number}
        mount_height_m: {type: number}
        slide_range_m: {type: array, items: {type: number}, minItems: 2, maxItems: 2}
        slide_start_m: {type: number}
        palm_stiffness_n_per_m: {type: number}
        palm_damping_ns_per_m: {type: number}
        link_length_m: {type: number}
        link_radius_m: {type: number}
        link_mass_kg: {type: number}
        finger_bases_m: {type: array, items: {type: array, items: {type: number}}}
        q1_range_rad: {type: array, items: {type: number}, minItems: 2, maxItems: 2}
        q2_range_rad: {type: array, items: {type: number}, minItems: 2, maxItems: 2}
        finger_stiffness_nm_per_rad: {type: number}
        finger_damping_nms_per_rad: {type: number}
        pad_start_m: {type: number}
        joints: {type: string, enum: [impulse, multibody]}
        planar_body_locks: {type: boolean, description: "Hold the palm to its slide and the links to turns about y by per-body axis locks instead of joint rows (impulse joints only). Default true (24 % faster; the lift-norm screen learned the hold as often, docs/reproduction.md §3.1); false is the joint-row world of every trial before this option, and a stored spec without the field reads as false."}
        ball_y_spring_n_per_m: {type: number}
        control_dt_s: {type: number}
        substeps: {type: integer}
        solver_iterations: {type: integer}
        stabilization_iterations: {type: integer}
        pgs_iterations: {type: integer, minimum: 1, maximum: 100}
        warmstart_joints: {type: boolean}
        length_unit_m: {type: number}
        ball_damping: {type: string, enum: [solver_motors, exact_decay]}
        continuous_collision: {type: boolean}
        reset_joint_noise_rad: {type: number}
        reset_slide_noise_m: {type: number}
        desired_centre_height_m: {type: number}
        lift_penalty_scale_per_m: {type: number}
        lift_band_half_width_mm: {type: number}
        knuckle_radius_m: {type: number, description: 'radius of the knuckle cylinder at every hinge; 0 = no knuckles'}
        knuckle_length_m: {type: number}
        knuckle_mass_kg: {type: number}
        pad_mass_kg: {type: number, description: extra mass of each fingertip pad, at the pad's centre}
        slide_frictionloss_n: {type: number, description: 'dry friction of the slide (the largest force it applies); 0 = none'}
        slide_friction_damping_ns_per_m: {type: number, description: regularisation of the slide's dry friction (the viscous slope below the cap)}
        finger_frictionloss_nm: {type: number, description: 'dry friction of every finger hinge; 0 = none'}
        mcp_friction_damping_nms_per_rad: {type: number}
        pip_friction_damping_nms_per_rad: {type: number}
        action_mapping: {type: string, enum: [normalized, physical], description: 'what an action means: [−1, 1] mapped onto each actuator''s range (normalized), or the servo''s target in physical units (physical)'}
        reset_ball_noise_m: {type: number}
        reset_ball_angle_noise_rad: {type: number}
        reset_linear_velocity_noise_m_s: {type: number}
        reset_angular_velocity_noise_rad_s: {type: number}
        steps_per_episode: {type: integer, minimum: 1, description: 'the world''s own episode length; a sweep''s and a trial spec''s `steps_per_episode` win over it (what runs)'}
    PpoOverrides:
      type: object
      description: |
        Any PPO setting (experiment::PpoConfig) by name, laid over the profile's; an unknown key
        or a bad value is a 422 naming `ppo.KEY`.
      properties:
        hidden: {type: integer}
        gamma: {type: number}
        lambda: {type: number}
        epochs: {type: integer}
        minibatch: {type: integer}
        clip: {type: number}
        ent_coef: {type: number}
        vf_coef: {type: number}
        learning_rate: {type: number}
        adam_eps: {type: number}
        log_std_init: {type: number}
        init: {type: string, enum: [orthogonal, normc]}
        obs_norm: {type: boolean}
        max_grad_norm: {type: [number, 'null']}
        minibatch_adv_norm: {type: boolean}
        clip_value: {type: boolean}
        rollout_steps: {type: integer, description: 'steps per rollout; 0 = one episode (specification §4), otherwise PPO1 segments across episode ends. More than a trial''s episodes × steps_per_episode is a 422 naming ppo.rollout_steps (the policy would never be updated)'}
        lr_phase_end_samples: {type: array, items: {type: integer}, description: 'LR phase ends fixed in samples (the authors: [1000000, 2000000]); empty = the curriculum''s'}
        log_std_range: {type: [array, 'null'], items: {type: number}, description: '[low, high] bounds on log σ; null = unbounded'}
        target_kl: {type: [number, 'null'], description: 'stop the update''s epochs at the first minibatch whose approximate KL exceeds 1.5 × this (SB3''s target_kl); null = never'}
        target_kl_updates: {type: [integer, 'null'], minimum: 1, description: 'apply target_kl to the first this many updates only (needs target_kl); null = every update'}
        target_kl_after: {type: [number, 'null'], description: 'the limit after the first target_kl_updates updates (needs target_kl_updates); null = no limit after them'}
        action_noise_correlation: {type: number, minimum: 0, exclusiveMaximum: 1, description: 'correlation of the sampling noise from one control step to the next (AR(1), restarted each episode); 0 = independent draws, as in PPO1'}
        reward_scale: {type: number, minimum: 0.000001, maximum: 1000000, description: 'The learner sees each reward times this (value targets and value loss in these units; episode metrics are not scaled). 1 in specification §4.'}
        backprop: {type: string, enum: [fused, candle], description: 'the update''s gradient code: the hand-written fused path (default) or candle''s autograd (reproduces trials run before the fused path)'}
    ResolvedSweep:
      type: object
      description: the definition after presets and defaults, as stored
      properties:
        name: {type: string}
        curricula: {type: array, items: {$ref: '#/components/schemas/Curriculum'}}
        tactile: {type: array, items: {$ref: '#/components/schemas/Tactile'}}
        objects: {type: array, items: {$ref: '#/components/schemas/ObjectSpec'}}
        seeds: {type: array, items: {type: integer}}
        episodes: {type: integer}
        steps_per_episode: {type: integer}
        lr_schedules: {type: array, items: {$ref: '#/components/schemas/LrSchedule'}}
        variants:
          type: array
          description: one per variant (a single one named "" when the sweep lists none), fully resolved
          items:
            type: object
            properties:
              name: {type: string}
              profile: {$ref: '#/components/schemas/Profile'}
              world: {$ref: '#/components/schemas/WorldOverrides', description: every parameter of the variant's world}
              ppo: {$ref: '#/components/schemas/PpoOverrides', description: every PPO setting of the variant}
        checkpoint_every: {type: integer}
        replay_every: {type: integer, description: absent only in definitions stored before the field existed (their trials replay at every checkpoint)}
        fork: {type: boolean, description: whether shared first phases run once (false in definitions stored before forks existed)}
        start_from: {$ref: '#/components/schemas/StartFrom'}
        hypotheses: {type: array, items: {$ref: '#/components/schemas/Hypothesis'}, description: 'the registered hypotheses, resolved (windows filled in)'}
        design: {$ref: '#/components/schemas/Design', description: 'the sequential design (present with hypotheses)'}
        registration:
          type: object
          properties:
            sha256: {type: string, description: 'SHA-256 of the hypotheses and design as registered'}
            registered_at: {type: number, description: Unix seconds}
        seed_blocks:
          type: array
          description: 'the seeds each look added, for the cells an open hypothesis needed'
          items:
            type: object
            properties:
              seeds: {type: array, items: {type: integer}}
              cells: {type: array, items: {$ref: '#/components/schemas/Cells'}}
    StartFrom:
      type: object
      additionalProperties: false
      required: [sweep, episode]
      description: |
        Start every trial from a state another sweep stored (a bifurcation experiment): each trial
        starts from the trial of sweep `sweep` that computed the same first `episode` episodes (the
        same seed, ball, tactile mode, world, learner, phases so far and learning-rate multipliers)
        and holds its checkpoint after exactly `episode` episodes — every finished trial holds its
        last. `episode` must be a phase boundary of every curriculum of the sweep. That trial's rows
        and replays up to there become the new trial's (CSV, summaries and figures read as if it
        had run whole, and are bit for bit what it would have given); only the rest is simulated.
        A trial with no such source makes the request a 422 naming `start_from` and why (a missing
        sweep `start_from.sweep`, a bad boundary `start_from.episode`). The sweep's own forks are
        off. The other sweep may be deleted afterwards.
      properties:
        sweep: {type: integer, minimum: 1}
        episode: {type: integer, minimum: 1}
    SweepStatus:
      type: object
      required: [id, name, state, trials, episodes_done, episodes_total]
      properties:
        id: {type: integer}
        name: {type: string}
        state: {type: string, enum: [queued, running, done, cancelled, failed]}
        created_at: {type: number, description: unix seconds}
        finished_at: {type: [number, 'null']}
        trials:
          type: object
          properties:
            total: {type: integer}
            queued: {type: integer}
            running: {type: integer}
            done: {type: integer}
            failed: {type: integer}
            cancelled: {type: integer}
        episodes_done: {type: integer}
        episodes_total: {type: integer, description: rows the sweep produces (trials × episodes)}
        episodes_simulated: {type: integer, description: 'episodes its trials simulate: episodes_total less the prefixes forked trials take from their parents'}
        episodes_per_trial: {type: integer}
        throughput_episodes_per_s: {type: number, description: over the last minute}
        eta_s: {type: [number, 'null'], description: 'seconds left at the last minute''s rate; null while no worker holds one of its trials (or before any rate), 0 once it ended'}
        workers_connected: {type: integer, description: 'workers the coordinator heard from within the lease TTL, idle ones included (GET /api/workers), and at least workers_running'}
        workers_running: {type: integer, description: distinct workers holding a lease on this sweep}
        definition: {$ref: '#/components/schemas/ResolvedSweep'}
        tags: {type: array, items: {type: string}, description: 'the sweep''s tags (PATCH /api/sweeps/{id})'}
        note: {type: string, description: the sweep's note ("" when none)}
    Labels:
      type: object
      additionalProperties: false
      description: A sweep's tags and note, never part of its definition.
      properties:
        tags:
          type: [array, 'null']
          maxItems: 16
          uniqueItems: true
          items: {type: string, pattern: '^[A-Za-z0-9_.:/-]{1,32}$'}
          description: each tag once; they replace the old ones (null or absent leaves them as they are)
        note: {type: [string, 'null'], maxLength: 2000, pattern: '^[^\u0000-\u0008\u000b-\u001f\u007f-\u009f]*$', description: 'no control characters other than newline and tab; null (or absent) leaves the note as it is'}
    Trial:
      type: object
      properties:
        id: {type: integer}
        sweep_id: {type: integer}
        idx: {type: integer, description: position in the sweep's queue (seeds vary slowest)}
        cell: {type: integer, description: the variant × object × tactile × curriculum × lr schedule combination, numbered in queue order}
        variant: {type: string, description: the sweep variant ("" when the sweep lists none)}
        curriculum: {type: string}
        tactile: {type: string}
        object: {type: string}
        seed: {type: integer}
        lr_schedule: {type: string}
        desired_lift_mm: {type: number}
        episodes: {type: integer, description: episodes in the trial}
        checkpoint_episode: {type: [integer, 'null']}
        fail_reason: {type: [string, 'null'], description: set once failed}
        state: {type: string, enum: [queued, running, done, failed, cancelled]}
        attempts: {type: integer, description: failed attempts so far (expired or failed leases)}
        worker: {type: [string, 'null']}
        last_episode: {type: integer, description: highest episode stored (0 if none)}
        episodes_stored: {type: integer}
        latest: {oneOf: [{$ref: '#/components/schemas/EpisodeMetrics'}, {type: 'null'}]}
        fork_parent: {type: integer, description: 'present on a branch: the trial whose first fork_episode episodes it shares'}
        fork_episode: {type: integer, description: present on a branch; the boundary it starts from}
        started_from: {type: integer, description: 'present on a trial of a sweep with start_from: the trial of the other sweep whose first fork_episode episodes and checkpoint it started from'}
        fork_state: {type: string, enum: [waiting, forked, fallback], description: 'present on a branch: waiting for the parent''s checkpoint at the boundary (not leased meanwhile), forked (started from it), or fallback (the parent ended or passed the boundary without it; runs from its first episode)'}
    Lease:
      type: object
      required: [lease, trial, spec, checkpoint, episodes_stored]
      properties:
        lease:
          type: object
          properties:
            id: {type: integer}
            token: {type: string, description: send as X-Lease-Token on every call on this lease}
            ttl_s: {type: number}
            expires_at: {type: number, description: unix seconds}
        trial:
          type: object
          properties:
            id: {type: integer}
            sweep_id: {type: integer}
            attempt: {type: integer, description: 1 + failed attempts before this lease}
        spec: {$ref: '#/components/schemas/TrialSpec'}
        checkpoint:
          oneOf:
            - type: 'null'
            - type: object
              properties:
                episode: {type: integer}
                bytes: {type: integer}
                url: {type: string, description: '/api/leases/{id}/checkpoint'}
                forked_from:
                  type: object
                  description: present when the checkpoint is the fork parent's, taken at the boundary; its header names that trial's curriculum
                  properties:
                    trial_id: {type: integer}
                    curriculum: {type: string}
        episodes_stored: {type: integer, description: highest episode n such that 1..=n are all stored}
        checkpoint_at:
          type: array
          items: {type: integer}
          description: episodes after which the coordinator needs this trial's checkpoint (branches fork there); the worker uploads those whatever its checkpoint interval. Absent when none
    LeaseRenewal:
      type: object
      properties:
        expires_at: {type: number}
        ttl_s: {type: number}
    LeaseEnd:
      type: object
      properties:
        trial_id: {type: integer}
        trial_state: {type: string, enum: [queued, running, done, failed, cancelled]}
        attempts: {type: integer}
    TrialSpec:
      type: object
      description: 'Everything a worker needs to run the trial: the same spec and seed give the same rows, bit for bit, on the same build'
      required: [curriculum, tactile, object, seed, episodes, steps_per_episode, ppo, lr_schedule, checkpoint_every, profile, world]
      properties:
        curriculum: {$ref: '#/components/schemas/Curriculum'}
        tactile: {$ref: '#/components/schemas/Tactile'}
        object: {$ref: '#/components/schemas/ObjectSpec'}
        seed: {type: integer, minimum: 1}
        episodes: {type: integer, minimum: 1, description: 'episodes in the trial (its curriculum''s total)'}
        steps_per_episode: {type: integer, minimum: 1, description: 'control steps of 10 ms per episode; wins over the world''s own'}
        ppo: {$ref: '#/components/schemas/PpoOverrides', description: 'every PPO setting (each field present)'}
        lr_schedule: {$ref: '#/components/schemas/LrSchedule'}
        checkpoint_every: {type: integer, minimum: 0, description: 'a checkpoint after every this many episodes (0: never)'}
        replay_every: {type: integer, minimum: 0, description: 'an evaluation replay after every this many episodes and at the end (0: at the end only); absent on specs stored before the field (a replay at every checkpoint)'}
        lr_phase_scales: {type: array, items: {type: number}, description: 'scale of the piecewise LR scheduler in each curriculum phase; absent (or missing entries) means 1'}
        profile: {$ref: '#/components/schemas/Profile', description: 'the profile the world and learner started from (for display: `world` and `ppo` are what runs)'}
        variant: {type: string, description: 'the sweep variant the trial belongs to; absent when the sweep has none'}
        world: {$ref: '#/components/schemas/WorldOverrides', description: 'every parameter of the world (each field present)'}
    Curriculum:
      type: object
      description: a custom curriculum (or, in a trial's spec, the curriculum the trial runs)
      required: [id, phases]
      additionalProperties: false
      properties:
        id: {type: string, description: '1 to 32 printable characters, not starting with = + - @; a preset''s id (C1 … C5a) only when the phases are that preset''s exactly'}
        phases:
          type: array
          minItems: 1
          items: {$ref: '#/components/schemas/Phase'}
    Phase:
      type: object
      required: [c_l, c_r, episodes]
      additionalProperties: false
      description: 'one phase of a curriculum: the reward''s lift and rotation weights for this many episodes'
      properties:
        c_l: {type: number, description: weight of the lift term}
        c_r: {type: number, description: weight of the rotation term}
        episodes: {type: integer, minimum: 1, description: 'the phase''s length; with until, its longest (the last phase takes the episodes left)'}
        until: {$ref: '#/components/schemas/Criterion'}
    CurriculumPreset:
      type: string
      enum: [C1, C2, C3, C4, C5, C1a, C5a]
      description: 'C1 [L | L+R], C2 [R | L+R], C3 [L+R | L+R], C4 [L+R | R], C5 [L+R | L] (what is rewarded, lift L and rotation R, in each half); C1a, C5a: C1 and C5 whose first phase ends on its skill (C1a: lift success ≥ 85 % averaged over the last 50 episodes; C5a: the return''s last three 50-episode means within 50 of each other, not before episode 250), at the latest at the middle episode'
    Tactile:
      type: string
      enum: [none, 3d, normal, binary]
      x-enum-varnames: [NONE, FORCE_3D, NORMAL, BINARY]
      description: 'what the fingertips sense: nothing (No-tactile), the 3D contact force, its normal component, or contact yes/no'
    BallPreset:
      type: string
      enum: [O1, O2, O3, O4]
      description: the paper's four balls
    LrSchedule:
      type: string
      enum: [constant, linear, piecewise]
      description: 'the learning rate over training: constant, linear decay, or the curriculum-based piecewise scheduler'
    Profile:
      type: string
      enum: [paper, authors, lift, lift-norm, lift-batch, lift-kl, lift-wide]
      description: the study profile, the world and learner every trial starts from
    Preset:
      type: string
      enum: [paper, paper-lift, paper-lift-norm, paper-lift-kl, paper-lift-wide, quick, paper-claims]
      description: a named sweep definition whose values the fields given override
    ObjectSpec:
      type: object
      required: [id, mass_kg, radius_m, x_stiffness_n_per_m, x_damping_ns_per_m, z_damping_ns_per_m, rot_damping_nms_per_rad]
      properties:
        id: {type: string, minLength: 1, maxLength: 32, description: 'printable, not starting with = + - @ (it is a CSV column); a preset''s id (O1 … O4) only when every value is that preset''s'}
        mass_kg: {type: number}
        radius_m: {type: number}
        x_stiffness_n_per_m: {type: number}
        x_damping_ns_per_m: {type: number}
        z_damping_ns_per_m: {type: number}
        rot_damping_nms_per_rad: {type: number}
    EpisodeMetrics:
      type: object
      description: experiment::EpisodeMetrics; every number finite and |v| ≤ 1e9; lift_success_pct, contact_pct and grasp_pct in [0, 100] (grasp_pct is the % of steps with the ball in the band and at least two fingers touching it, any of their links; null or absent when the worker's build does not measure it), clip_frac in [0, 1], minibatch_steps an integer in [0, 1e8] (the Adam steps the update after the episode took; fewer than epochs × minibatches when a KL limit ended it early; null or absent when the worker's build does not record it), lr_mult ≥ 0, reward_lift ≤ 0; `episode` 1-based in 1..=episodes and unique within a batch
      required: [episode, c_r, c_l, lr_mult, cumulative_reward, reward_rot, reward_lift, mean_lift_mm, max_lift_mm, lift_success_pct, rotations, contact_pct, policy_loss, value_loss, entropy, approx_kl, clip_frac]
      properties:
        episode: {type: integer, minimum: 1, maximum: 100000}
        c_r: {type: number, minimum: -1000000000, maximum: 1000000000}
        c_l: {type: number, minimum: -1000000000, maximum: 1000000000}
        lr_mult: {type: number, minimum: 0, maximum: 1000000000}
        cumulative_reward: {type: number, minimum: -1000000000, maximum: 1000000000}
        reward_rot: {type: number, minimum: -1000000000, maximum: 1000000000}
        reward_lift: {type: number, minimum: -1000000000, maximum: 0}
        mean_lift_mm: {type: number, minimum: -1000000000, maximum: 1000000000}
        max_lift_mm: {type: number, minimum: -1000000000, maximum: 1000000000}
        lift_success_pct: {type: number, minimum: 0, maximum: 100}
        rotations: {type: number, minimum: -1000000000, maximum: 1000000000}
        contact_pct: {type: number, minimum: 0, maximum: 100}
        grasp_pct: {type: [number, "null"], minimum: 0, maximum: 100}
        policy_loss: {type: number, minimum: -1000000000, maximum: 1000000000}
        value_loss: {type: number, minimum: -1000000000, maximum: 1000000000}
        entropy: {type: number, minimum: -1000000000, maximum: 1000000000}
        approx_kl: {type: number, minimum: -1000000000, maximum: 1000000000}
        clip_frac: {type: number, minimum: 0, maximum: 1}
        minibatch_steps: {type: [integer, "null"], minimum: 0, maximum: 100000000}
    ReplayListing:
      type: object
      required: [episode, lift_success_pct, rotations, mean_lift_mm, frames, has_policy]
      properties:
        episode: {type: integer, minimum: 1}
        lift_success_pct: {type: number}
        rotations: {type: number}
        mean_lift_mm: {type: number}
        frames: {type: integer}
        has_policy: {type: boolean, description: the policy that played it is downloadable (the trial's final one)}
    Replay:
      type: object
      description: >-
        experiment::replay::Replay: one evaluation episode (the policy's mean action, reset with
        `eval_seed`, in the trial's world), a frame after every `every`-th control step and after the last.
        Each frame holds the `columns`' values (SI units, the names of `waddington sim`'s trace columns).
        Refused (422, naming the field) unless `episode` is in 1..=episodes and equals the path's,
        `columns` is exactly the list below, there are as many frames as `steps` and `every` make, and
        every value is finite. Unknown fields are refused.
      required: [episode, eval_seed, steps, control_dt_s, every, lift_success_pct, rotations, mean_lift_mm, geometry, columns, frames]
      additionalProperties: false
      properties:
        episode: {type: integer, minimum: 1}
        eval_seed: {type: integer}
        steps: {type: integer, minimum: 1, maximum: 100000, description: at most the trial's steps per episode (422 naming `steps`)}
        control_dt_s: {type: number}
        every: {type: integer, minimum: 1, maximum: 1000}
        lift_success_pct: {type: number, minimum: 0, maximum: 100}
        rotations: {type: number}
        mean_lift_mm: {type: number}
        geometry:
          type: object
          description: the hand and ball in the x–z plane (m)
          required: [palm_radius_m, palm_thickness_m, link_length_m, link_radius_m, pad_start_m, finger_bases_m, closing_sign, ball_radius_m, lift_band_z_m]
          properties:
            palm_radius_m: {type: number}
            palm_thickness_m: {type: number}
            link_length_m: {type: number}
            link_radius_m: {type: number}
            pad_start_m: {type: number}
            finger_bases_m:
              description: each finger's base hinge (x, z) in the palm frame, index, middle, thumb
              type: array
              items: {type: array, items: {type: number}, minItems: 2, maxItems: 2}
              minItems: 3
              maxItems: 3
            closing_sign: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
            ball_radius_m: {type: number}
            lift_band_z_m: {type: array, items: {type: number}, minItems: 2, maxItems: 2}
        columns:
          type: array
          items:
            type: string
            enum: [ball_x, ball_z, ball_theta, palm_z, q1_index, q2_index, q1_middle, q2_middle, q1_thumb, q2_thumb,
                   pad_index_t1, pad_index_t2, pad_index_n, pad_middle_t1, pad_middle_t2, pad_middle_n,
                   pad_thumb_t1, pad_thumb_t2, pad_thumb_n]
        frames:
          type: array
          items: {type: array, items: {type: number}, minItems: 19, maxItems: 19}
    Criterion:
      type: object
      description: >
        Ends an adaptive phase after the first episode at which the mean of `metric` over the phase's
        last `window` episodes is at least `at_least`, or (with `plateau`) at which the means of its last
        `plateau.windows` consecutive windows span less than `plateau.epsilon`; never before
        `min_episodes` episodes of the phase, never after its `episodes`. Not allowed on the last phase.
      required: [metric, window]
      additionalProperties: false
      properties:
        metric: {type: string, enum: [cumulative_reward, reward_rot, reward_lift, mean_lift_mm, max_lift_mm, lift_success_pct, rotations, contact_pct, grasp_pct]}
        window: {type: integer, minimum: 1, maximum: 1000, description: episodes per window mean}
        at_least: {type: number, description: 'threshold on the last window''s mean, in the metric''s units; exactly one of at_least and plateau'}
        plateau:
          type: object
          required: [epsilon, windows]
          additionalProperties: false
          properties:
            epsilon: {type: number, exclusiveMinimum: 0, description: 'largest spread (max - min) of the window means that counts as flat'}
            windows: {type: integer, minimum: 2, maximum: 16}
        min_episodes: {type: integer, minimum: 0, description: 'episodes of the phase before the rule is read (default 0)'}
    TrialSwitches:
      type: object
      required: [trial_id, curriculum, tactile, object, seed, lr_schedule, switch_episodes]
      properties:
        trial_id: {type: integer}
        variant: {type: string}
        curriculum: {type: string}
        tactile: {type: string}
        object: {type: string}
        seed: {type: integer}
        lr_schedule: {type: string}
        switch_episodes: {type: array, items: {type: integer}, description: 'episodes done at each switch the trial made (the CSV''s coefficients change on the next row)'}
    Summary:
      type: object
      properties:
        sweep_id: {type: integer}
        name: {type: string}
        state: {type: string}
        every: {type: integer}
        episodes_total: {type: integer, description: episodes per trial}
        switch_after_episodes: {type: array, items: {type: integer}, description: 'episodes after which every trial of a curriculum switches (an adaptive phase''s switch is each trial''s own: trial_switches)'}
        trial_switches: {type: array, items: {$ref: '#/components/schemas/TrialSwitches'}, description: 'the trials of adaptive curricula with the switches each made; empty when no curriculum is adaptive'}
        checkpoints: {type: array, items: {type: integer}}
        rotations_clipped_at_zero: {type: boolean, const: true}
        groups:
          type: array
          items:
            type: object
            properties:
              variant: {type: string, description: '"" when the sweep lists no variants'}
              object: {type: string}
              tactile: {type: string}
              curriculum: {type: string}
              lr_schedule: {type: string}
              points:
                type: array
                items:
                  type: object
                  properties:
                    episode: {type: integer}
                    lift_success_pct: {$ref: '#/components/schemas/Describe'}
                    mean_lift_mm: {$ref: '#/components/schemas/Describe'}
                    rotations: {$ref: '#/components/schemas/Describe'}
                    cumulative_reward: {$ref: '#/components/schemas/Describe'}
                    grasp_pct:
                      $ref: '#/components/schemas/Describe'
                      description: 'steps in the band with two fingers on the ball (%), a hold rather than a juggle; over the trials whose rows measured it (count 0 in sweeps recorded before it was)'
        finals:
          type: array
          description: per trial, its latest stored episode (the final one once done)
          items:
            type: object
            properties:
              trial_id: {type: integer}
              variant: {type: string, description: absent when the sweep lists no variants}
              curriculum: {type: string}
              tactile: {type: string}
              object: {type: string}
              seed: {type: integer}
              lr_schedule: {type: string}
              episode: {type: integer}
              cumulative_reward: {type: number}
              mean_lift_mm: {type: number}
              lift_success_pct: {type: number}
              rotations: {type: number}
              grasp_pct: {type: [number, 'null'], minimum: 0, maximum: 100, description: 'steps in the band with two fingers on the ball (%) at that episode; null where the trial''s rows did not measure it (a worker older than the measure)'}
              desired_lift_mm: {type: number}
        anova:
          type: array
          description: one-way ANOVA of curriculum at the last episode, per variant × object × tactile × lr schedule and metric (trials that finished; for grasp_pct those of them that measured it, and no entry where none did)
          items:
            type: object
            properties:
              variant: {type: string}
              object: {type: string}
              tactile: {type: string}
              lr_schedule: {type: string}
              metric: {$ref: '#/components/schemas/SummaryMetric'}
              groups: {type: integer}
              n: {type: integer}
              f: {type: [number, 'null']}
              p: {type: [number, 'null']}
        paired:
          type: array
          description: paired-by-seed differences (a − b) between curricula at the last episode, with paired t-tests Holm-corrected over every pair of the same variant × object × tactile × schedule × metric (for grasp_pct, over the seeds both measured)
          items:
            type: object
            properties:
              variant: {type: string}
              object: {type: string}
              tactile: {type: string}
              lr_schedule: {type: string}
              metric: {$ref: '#/components/schemas/SummaryMetric'}
              a: {type: string}
              b: {type: string}
              difference: {$ref: '#/components/schemas/Describe'}
              p: {type: [number, 'null'], description: two-sided paired t-test; null below two seeds or without variance}
              p_holm: {type: [number, 'null'], description: p after Holm's step-down correction within its family}
        anova2:
          type: array
          description: |
            Two-way ANOVA (curriculum × tactile mode, with interaction) at the last episode, per
            variant × object × lr schedule and metric, over the seeds that finished in every
            curriculum and tactile mode (a balanced design); absent for fewer than 2 curricula,
            2 modes or 2 such seeds. F and p from Fisher's F (statrs).
          items:
            type: object
            properties:
              variant: {type: string}
              object: {type: string}
              lr_schedule: {type: string}
              metric: {$ref: '#/components/schemas/SummaryMetric'}
              effect: {type: string, enum: [curriculum, tactile, interaction]}
              df: {type: number}
              df_error: {type: number}
              f: {type: number}
              p: {type: number}
              partial_eta_sq: {type: number, description: SS_effect / (SS_effect + SS_error)}
              seeds: {type: integer, description: 'seeds per cell (for grasp_pct, those whose trials measured it in every cell)'}
        tactile_paired:
          type: array
          description: No-tactile minus each other tactile mode (a − b), paired by seed, per variant × object × lr schedule × curriculum and metric
          items:
            type: object
            properties:
              variant: {type: string}
              object: {type: string}
              lr_schedule: {type: string}
              curriculum: {type: string}
              metric: {$ref: '#/components/schemas/SummaryMetric'}
              a: {type: string, const: none}
              b: {type: string}
              difference: {$ref: '#/components/schemas/Describe'}
              p: {type: [number, 'null']}
        reliable:
          type: array
          description: 'per variant × object × tactile × lr schedule × curriculum, for final lift success and rotations: the interquartile mean of the finished trials with a 95 % percentile bootstrap interval (1,000 resamples, ChaCha8 seed 1), as rliable reports'
          items:
            type: object
            properties:
              variant: {type: string}
              object: {type: string}
              tactile: {type: string}
              lr_schedule: {type: string}
              metric: {type: string, enum: [lift_success_pct, rotations]}
              curriculum: {type: string}
              n: {type: integer}
              iqm: {type: [number, 'null']}
              interval: {type: [array, 'null'], items: {type: number}}
        improvement:
          type: array
          description: 'per cell and pair of curricula (a, b), for final lift success and rotations: P(a trial of a ends above one of b), ties half, with a 95 % bootstrap interval'
          items:
            type: object
            properties:
              variant: {type: string}
              object: {type: string}
              tactile: {type: string}
              lr_schedule: {type: string}
              metric: {type: string, enum: [lift_success_pct, rotations]}
              a: {type: string}
              b: {type: string}
              probability: {type: [number, 'null'], minimum: 0, maximum: 1}
              interval: {type: [array, 'null'], items: {type: number}}
    Vocabulary:
      type: object
      additionalProperties: false
      required: [curricula, extra_colours, band_colour, tactile, objects, lr_schedules, presets]
      properties:
        curricula:
          type: array
          description: the paper's curricula in order, each with its label (e.g. "C1 [L | L+R]") and colour
          items: {$ref: '#/components/schemas/VocabularyEntry'}
        extra_colours:
          type: array
          minItems: 1
          description: |
            A curriculum not in `curricula` is drawn in extra_colours[h mod the list's length],
            h the FNV-1a 64-bit hash of its id's UTF-8 bytes (offset basis 0xcbf29ce484222325,
            prime 0x100000001b3).
          items: {$ref: '#/components/schemas/Colour'}
        band_colour: {$ref: '#/components/schemas/Colour'}
        tactile:
          type: array
          items: {$ref: '#/components/schemas/VocabularyEntry'}
        objects:
          type: array
          items:
            type: object
            additionalProperties: false
            required: [id, mass_g, radius_mm]
            properties:
              id: {type: string}
              mass_g: {type: number}
              radius_mm: {type: number}
        lr_schedules:
          type: array
          items: {$ref: '#/components/schemas/VocabularyEntry'}
        presets:
          type: array
          description: the presets in the form's order, with the values the coordinator applies for each
          items:
            type: object
            additionalProperties: false
            required: [id, summary, name, curricula, tactile, objects, seeds, episodes, steps_per_episode, lr_schedule, checkpoint_every, profile]
            properties:
              id: {type: string, enum: [paper, paper-lift, paper-lift-norm, paper-lift-kl, paper-lift-wide, quick]}
              summary: {type: string}
              name: {type: string}
              curricula: {type: array, items: {type: string}}
              tactile: {type: array, items: {type: string}}
              objects: {type: array, items: {type: string}}
              seeds: {type: integer, minimum: 1, description: 'n: seeds 1..=n'}
              episodes: {type: integer, minimum: 1}
              steps_per_episode: {type: integer, minimum: 1}
              lr_schedule: {type: array, items: {$ref: '#/components/schemas/LrSchedule'}}
              checkpoint_every: {type: integer, minimum: 0}
              profile: {$ref: '#/components/schemas/Profile', description: the study profile its trials run in}
    VocabularyEntry:
      type: object
      additionalProperties: false
      required: [id, label]
      properties:
        id: {type: string}
        label: {type: string}
        colour: {$ref: '#/components/schemas/Colour'}
    Colour:
      type: string
      pattern: '^#[0-9a-f]{6}$'
    SummaryMetric:
      type: string
      description: a metric the summary tests at the last episode; each cell's tests list them in this order (server::model::SummaryMetrics::NAMES), grasp_pct over the trials whose rows measured it
      enum: [lift_success_pct, mean_lift_mm, rotations, cumulative_reward, grasp_pct]
    Describe:
      type: object
      properties:
        count: {type: integer}
        mean: {type: number}
        sd: {type: number}
        ci95: {type: number, description: half-width of the 95% CI of the mean (Student t)}
