openapi: 3.1.0
info:
  title: uavsearch
  version: 0.1.0
  description: |
    Cooperative search by heterogeneous UAV fleets. Errors are JSON
    `{"error": "...", "field": "..."}`. With `--token`, every `/api` route
    needs `Authorization: Bearer <token>` (the stream also takes
    `?token=`). Every route may answer `408` when a request takes over
    30 s, and the server closes connections that take over 10 s to send
    their headers.
servers:
  - url: http://127.0.0.1:8080
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
  schemas:
    Error:
      type: object
      required: [error]
      properties:
        error: {type: string}
        field: {type: string}
    Mission:
      type: object
      description: A mission document (see the README and `GET /api/scenarios/{name}` for a complete example).
      required: [area, vehicle_types, fleet]
      additionalProperties: true
    Created:
      type: object
      required: [id]
      properties:
        id: {type: integer}
        name: {type: string}
    RunRequest:
      type: object
      additionalProperties: false
      description: Exactly one of `mission_id`, `mission` and `scenario`.
      properties:
        mission_id: {type: integer, minimum: 1}
        mission: {$ref: '#/components/schemas/Mission'}
        scenario: {type: string}
        variant: {type: string}
        seed: {type: integer, minimum: 0}
        mode: {type: string, enum: [batch, live]}
        speed: {type: number, exclusiveMinimum: 0, maximum: 1000}
        duration: {type: number, exclusiveMinimum: 0}
    Event:
      type: object
      required: [step, t, kind]
      properties:
        step: {type: integer}
        t: {type: number}
        kind: {type: string}
      additionalProperties: true
    RunCommand:
      type: object
      required: [kind]
      description: |
        One of: `{"kind": "lose_uav", "uav": N}`; `{"kind":
        "add_denied_area", "area": {...}}` (a mission denied area);
        `{"kind": "move_denied_area", "id": N, "x": X, "y": Y, "motion":
        {...}?}`; `{"kind": "add_prior", "prior": {"x", "y", "c", "v"}}`;
        `{"kind": "pause"}`; `{"kind": "resume"}`; `{"kind": "set_speed",
        "speed": S}` with S in (0, 1000].
      properties:
        kind: {type: string, enum: [lose_uav, add_denied_area, move_denied_area, add_prior, pause, resume, set_speed]}
      additionalProperties: true
    Run:
      type: object
      required: [id, status, seed, mode, steps_total, steps_done]
      properties:
        id: {type: integer}
        mission_id: {type: [integer, 'null']}
        scenario: {type: [string, 'null']}
        variant: {type: [string, 'null']}
        seed: {type: integer}
        mode: {type: string}
        speed: {type: number}
        status: {type: string, enum: [queued, running, done, failed, cancelled, interrupted]}
        steps_total: {type: integer}
        steps_done: {type: integer}
        progress: {type: number}
        summary: {type: [object, 'null']}
        error: {type: [string, 'null']}
        created_at: {type: string}
        started_at: {type: [string, 'null']}
        finished_at: {type: [string, 'null']}
  responses:
    BadRequest:
      description: Malformed request.
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    Unprocessable:
      description: Well-formed but invalid; `field` names what is wrong.
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    NotFound:
      description: No such resource.
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    Unauthorized:
      description: Missing or wrong bearer token.
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    Conflict:
      description: The run is not in a state that allows this.
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    Busy:
      description: The queue is full; retry after the `Retry-After` seconds.
      headers:
        Retry-After:
          schema: {type: integer}
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    Timeout:
      description: The request took over 30 s.
  parameters:
    Id:
      name: id
      in: path
      required: true
      schema: {type: integer, minimum: 1}
    Limit:
      name: limit
      in: query
      schema: {type: integer, minimum: 1, maximum: 1000, default: 100}
    Offset:
      name: offset
      in: query
      schema: {type: integer, minimum: 0, default: 0}
security:
  - bearer: []
paths:
  /openapi.yaml:
    get:
      summary: This document.
      security: []
      responses:
        '200':
          description: The OpenAPI document.
          content:
            application/yaml: {}
  /api/health:
    get:
      summary: Liveness.
      responses:
        '200':
          description: The service is up.
          content:
            application/json:
              schema:
                type: object
                properties:
                  status: {type: string}
                  version: {type: string}
        '401': {$ref: '#/components/responses/Unauthorized'}
  /api/scenarios:
    get:
      summary: The built-in scenarios.
      responses:
        '200':
          description: Name, description and variants of each.
          content:
            application/json:
              schema:
                type: array
                items:
                  type: object
                  properties:
                    name: {type: string}
                    description: {type: string}
                    variants: {type: array, items: {type: string}}
        '401': {$ref: '#/components/responses/Unauthorized'}
  /api/scenarios/{name}:
    get:
      summary: A built-in scenario as a mission document.
      parameters:
        - name: name
          in: path
          required: true
          schema: {type: string}
      responses:
        '200':
          description: The mission document.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Mission'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/missions:
    get:
      summary: Stored missions.
      parameters:
        - $ref: '#/components/parameters/Limit'
        - $ref: '#/components/parameters/Offset'
      responses:
        '200':
          description: Id, name and creation time of each.
          content:
            application/json:
              schema:
                type: array
                items:
                  type: object
                  properties:
                    id: {type: integer}
                    name: {type: string}
                    created_at: {type: string}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
    post:
      summary: Validate and store a mission.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/Mission'}
      responses:
        '201':
          description: Stored.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Created'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '413':
          description: Body over the limit (2 MiB).
        '422': {$ref: '#/components/responses/Unprocessable'}
  /api/missions/{id}:
    get:
      summary: A stored mission.
      parameters:
        - $ref: '#/components/parameters/Id'
      responses:
        '200':
          description: The mission with its document.
          content:
            application/json:
              schema:
                type: object
                properties:
                  id: {type: integer}
                  name: {type: string}
                  created_at: {type: string}
                  mission: {$ref: '#/components/schemas/Mission'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/runs:
    get:
      summary: Runs, filtered and paged.
      parameters:
        - name: mission_id
          in: query
          schema: {type: integer}
        - name: status
          in: query
          schema: {type: string, enum: [queued, running, done, failed, cancelled, interrupted]}
        - $ref: '#/components/parameters/Limit'
        - $ref: '#/components/parameters/Offset'
      responses:
        '200':
          description: The runs.
          content:
            application/json:
              schema:
                type: array
                items: {$ref: '#/components/schemas/Run'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
    post:
      summary: Start a run. `batch` runs as fast as it can; `live` paces its steps at `dt / speed` seconds and takes commands.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/RunRequest'}
      responses:
        '202':
          description: Accepted and queued.
          content:
            application/json:
              schema:
                type: object
                properties:
                  id: {type: integer}
                  status: {type: string, enum: [queued]}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '413':
          description: Body over the limit (2 MiB).
        '422': {$ref: '#/components/responses/Unprocessable'}
        '503':
          description: The queue is full; retry after the `Retry-After` seconds.
          headers:
            Retry-After:
              schema: {type: integer}
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Error'}
  /api/runs/{id}:
    get:
      summary: A run with its status, progress and summary.
      parameters:
        - $ref: '#/components/parameters/Id'
      responses:
        '200':
          description: The run.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Run'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/runs/{id}/cancel:
    post:
      summary: Stop a queued or running run (it ends `cancelled`, keeping the steps stored so far).
      parameters:
        - $ref: '#/components/parameters/Id'
      responses:
        '202':
          description: The run will stop before its next step.
          content:
            application/json:
              schema:
                type: object
                properties:
                  id: {type: integer}
                  status: {type: string, enum: [cancelling]}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409':
          description: The run has already ended.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Error'}
  /api/runs/{id}/metrics:
    get:
      summary: The stored per-step series (JSON, or CSV with `format=csv` or `Accept text/csv`).
      parameters:
        - $ref: '#/components/parameters/Id'
        - name: format
          in: query
          schema: {type: string, enum: [json, csv]}
      responses:
        '200':
          description: The series.
          content:
            application/json:
              schema:
                type: object
                properties:
                  run: {type: integer}
                  series: {type: array, items: {type: object}}
            text/csv: {}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/runs/{id}/events:
    get:
      summary: The run's events in order.
      parameters:
        - $ref: '#/components/parameters/Id'
      responses:
        '200':
          description: The events.
          content:
            application/json:
              schema: {type: array, items: {type: object}}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/runs/{id}/resume:
    post:
      summary: Resume an interrupted run. It re-simulates from its seed and its stored commands to its last stored step (checked against the stored record) and carries on.
      parameters:
        - $ref: '#/components/parameters/Id'
      responses:
        '202':
          description: Queued again.
          content:
            application/json:
              schema:
                type: object
                properties:
                  id: {type: integer}
                  status: {type: string, enum: [queued]}
                  from_step: {type: integer}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
        '503': {$ref: '#/components/responses/Busy'}
  /api/runs/{id}/commands:
    post:
      summary: An order to a queued or running live run, applied before its next step and recorded as a `command` event.
      parameters:
        - $ref: '#/components/parameters/Id'
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/RunCommand'}
      responses:
        '200':
          description: Applied; the event that records it (`step` is the first step it affects).
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Event'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
        '413':
          description: Body over the limit (2 MiB).
        '422': {$ref: '#/components/responses/Unprocessable'}
  /api/runs/{id}/stream:
    get:
      summary: The run's frames over a WebSocket (upgrade required).
      description: |
        JSON text frames, each with a `type`: one `hello` (run, status,
        mode, current `step`, `steps_total`, `from_step`, `grid`, `origin`,
        true `targets`, the resolved `mission`); then one `step` per step
        from `from_step` (the step's record: `t`, global metrics and
        `uavs`; `links` that delivered, targets `found`, `events`, denied
        `areas` where they are, and `cells` — `{index, p, u}`, the global
        map cells whose quantised values (`round(v * 255)`) changed; the
        first frame past step 0 has `"full": true` and every cell); then
        `done` (`status`, `summary`). A client that falls over 256 frames
        behind gets `lagged` (`missed`, `next_step`) and continues from
        storage. The server pings every 15 s and drops a client that has
        not answered for 45 s; client frames are limited to 64 KiB. With a
        token set, browsers may connect only from this server's origin or
        an allowed CORS origin.
      parameters:
        - $ref: '#/components/parameters/Id'
        - name: from_step
          in: query
          schema: {type: integer, minimum: 0, default: 0}
        - name: token
          in: query
          description: The bearer token, for browsers.
          schema: {type: string}
      responses:
        '101':
          description: Switching to the WebSocket protocol.
        '400':
          description: Not a WebSocket upgrade, or a malformed query.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Error'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403':
          description: The page's Origin may not open the stream.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Error'}
        '404': {$ref: '#/components/responses/NotFound'}
        '405':
          description: Not a GET.
        '422': {$ref: '#/components/responses/Unprocessable'}
        '426':
          description: Upgrade required.
  /api/runs/{id}/uavs/{uav}/plan:
    get:
      summary: One UAV's flown track as a QGroundControl `.plan` (one waypoint per step, command 16, frame 3, `[lat, lon, alt]`; the area as an inclusion geofence, denied areas at t = 0 as exclusion polygons and circles).
      parameters:
        - $ref: '#/components/parameters/Id'
        - name: uav
          in: path
          required: true
          schema: {type: integer, minimum: 1}
      responses:
        '200':
          description: The plan file.
          content:
            application/json:
              schema:
                type: object
                required: [fileType, mission, geoFence, rallyPoints, version]
                properties:
                  fileType: {type: string, enum: [Plan]}
                  version: {type: integer}
                  mission: {type: object}
                  geoFence: {type: object}
                  rallyPoints: {type: object}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/runs/{id}/tracks:
    get:
      summary: Every UAV's flown track as GeoJSON (RFC 7946, lon/lat from the mission's origin; 0° N 0° E when it has none).
      parameters:
        - $ref: '#/components/parameters/Id'
        - name: footprints
          in: query
          description: Also each UAV's sensor footprints, one polygon per step, as a MultiPolygon feature.
          schema: {type: boolean, default: false}
      responses:
        '200':
          description: A FeatureCollection with one LineString per UAV (and a MultiPolygon of footprints with `footprints=true`).
          content:
            application/geo+json:
              schema:
                type: object
                properties:
                  type: {type: string, enum: [FeatureCollection]}
                  features: {type: array, items: {type: object}}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/experiments:
    post:
      summary: Start a Monte Carlo experiment over seeds and variants (the paper's Figs. 21-22).
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              description: Exactly one of `mission_id`, `mission` and `scenario`.
              properties:
                mission_id: {type: integer, minimum: 1}
                mission: {$ref: '#/components/schemas/Mission'}
                scenario: {type: string}
                variants: {type: array, items: {type: string}, maxItems: 16}
                runs: {type: integer, minimum: 1, maximum: 100, default: 10}
                seed_base: {type: integer, minimum: 0}
                duration: {type: number, exclusiveMinimum: 0}
      responses:
        '202':
          description: Accepted and queued.
          content:
            application/json:
              schema:
                type: object
                properties:
                  id: {type: integer}
                  status: {type: string, enum: [queued]}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '413':
          description: Body over the limit (2 MiB).
        '422': {$ref: '#/components/responses/Unprocessable'}
        '503':
          description: Too much work queued; retry after the `Retry-After` seconds.
          headers:
            Retry-After:
              schema: {type: integer}
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Error'}
  /api/experiments/{id}:
    get:
      summary: An experiment with, when done, each variant's mean curves with 95% bands and its summary.
      parameters:
        - $ref: '#/components/parameters/Id'
      responses:
        '200':
          description: The experiment.
          content:
            application/json:
              schema:
                type: object
                properties:
                  id: {type: integer}
                  status: {type: string, enum: [queued, running, done, failed, interrupted]}
                  request: {type: object}
                  runs_total: {type: integer}
                  result: {type: [object, 'null']}
                  error: {type: [string, 'null']}
                  created_at: {type: string}
                  finished_at: {type: [string, 'null']}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
