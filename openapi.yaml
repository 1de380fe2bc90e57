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
  - url: /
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
        reason:
          type: string
          description: Refused telemetry only.
          enum: [late, ahead, duplicate, out_of_order, outside_area, unknown_uav, lost_uav, invalid, not_running]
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
      oneOf:
        - required: [mission_id]
        - required: [mission]
        - required: [scenario]
      properties:
        mission_id: {type: integer, minimum: 1}
        mission: {$ref: '#/components/schemas/Mission'}
        scenario: {type: string, enum: [paper-homogeneous, paper-dynamic, sea-drift]}
        variant: {type: string, description: 'A variant of the mission (for the scenarios: S1, S2, S3, S1-offset, S2-offset, S3-offset, the baselines lawnmower and expanding-square, and the planners hedac and guided).'}
        seed: {type: integer, minimum: 0}
        mode: {type: string, enum: [batch, live]}
        speed: {type: number, minimum: 0.01, maximum: 1000, default: 1}
        duration: {type: number, exclusiveMinimum: 0}
        world:
          type: string
          enum: [simulated, external]
          default: simulated
          description: '`external` (with `mode: live`): a live planning session for vehicles that report telemetry; no simulated truth.'
        heartbeat_timeout:
          type: number
          minimum: 0.05
          maximum: 3600
          description: External sessions only. Seconds of silence after which a vehicle is marked lost (default 3 dt).
    Telemetry:
      type: object
      additionalProperties: false
      required: [uav, step, t, heading]
      description: |
        One vehicle's report for one step. The position is `x`, `y` (local
        metres, x east, y north from the area's south-west corner) or
        `lat`, `lon` (WGS84 degrees; only when the mission has
        `area.origin`). `detections` lists where the sensor saw something
        this step (cells, local positions or lat/lon); the rest of its
        footprint (known from its type) saw nothing. `battery` (0 to 1)
        is what its battery has left.
      properties:
        uav: {type: integer, minimum: 1, maximum: 4294967295}
        step: {type: integer, minimum: 0, maximum: 4294967295, description: 'The `step` of the next search point it flew to.'}
        t: {type: number, minimum: 0, description: The vehicle's time, s; strictly increasing per vehicle.}
        x: {type: number}
        y: {type: number}
        lat: {type: number}
        lon: {type: number}
        heading: {type: number, description: Degrees counterclockwise from east (the mission's convention).}
        altitude: {type: number}
        battery: {type: number, minimum: 0, maximum: 1, description: 'Battery left, a share of a full one: for a vehicle type with an `endurance` it replaces the engine''s own count and the return home is planned from it; ignored for other types.'}
        detections:
          type: array
          items:
            oneOf:
              - {type: object, additionalProperties: false, required: [cell], properties: {cell: {type: integer, minimum: 0, maximum: 4294967295}}}
              - {type: object, additionalProperties: false, required: [x, y], properties: {x: {type: number}, y: {type: number}}}
              - {type: object, additionalProperties: false, required: [lat, lon], properties: {lat: {type: number}, lon: {type: number}}}
    Plan:
      type: object
      required: [type, run, step, t, uavs, confirmed]
      description: |
        Every vehicle's plan after step `step` of an external session. Each
        of `uavs` has `uav`, `type`, `status` (`active`, `silent`: lost for
        silence, rejoins when it reports; `lost`: by command or schedule)
        and, when active, `next` (the next search point for step `step +
        1`: `x`, `y`, `lat`, `lon`, `alt`, `heading`, `step`, and the exact
        jump-grid `pose`), `sequence` (the planned points, next first) and
        `mission_item` (the next point as a QGroundControl SimpleItem,
        command 16, frame 3, params `[0, 0, 0, null, lat, lon, alt]`).
        `confirmed`: cells the global map confirms as targets.
      properties:
        type: {type: string, enum: [plan]}
        run: {type: integer}
        step: {type: integer}
        t: {type: number}
        uavs: {type: array, items: {type: object}}
        confirmed: {type: array, items: {type: object}}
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
        world: {type: string, enum: [simulated, external]}
        heartbeat_timeout: {type: number}
        pacing:
          type: object
          description: 'Live runs whose steps were timed: of the stored steps (`steps`), those published more than `tolerance_ms` after they were due (`late_steps`), and the latest lateness (`late_ms_max`, ms). Each live step''s record carries its own `late_ms`.'
          properties:
            tolerance_ms: {type: number}
            steps: {type: integer}
            late_steps: {type: integer}
            late_ms_max: {type: number}
        session:
          type: object
          description: 'An external session in progress: `pending_step`, `heartbeat_timeout`, `telemetry` (reports by outcome: accepted, late, ahead, duplicate, out_of_order, outside_area, unknown_uav, lost_uav, invalid, outside_footprint) and `vehicles` (`uav`, `status`, `silent_for` s, `reported`).'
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
    Deleted:
      description: Deleted, with every row that belonged to it.
    Busy:
      description: The queue is full (batch runs and experiments), or as many live sessions run as `serve --live-sessions` admits (live runs); retry after the `Retry-After` seconds.
      headers:
        Retry-After:
          schema: {type: integer}
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    TooLarge:
      description: Body over the limit (2 MiB).
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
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
      schema: {type: integer, minimum: 0, maximum: 9223372036854775807, default: 0}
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
                  backend:
                    type: string
                    enum: [sqlite, postgres]
                    description: The database the service keeps its runs in (`serve --db`).
                  role:
                    type: string
                    enum: [all, api, worker]
                    description: What this process does (`serve --role`).
                  member:
                    type: [string, 'null']
                    description: This process's id among the database's members (PostgreSQL), null on SQLite.
                  runs_held:
                    type: array
                    items: {type: integer}
                    description: The runs this process holds by a claim (a worker's), in id order.
                  tiles:
                    type: [string, 'null']
                    description: The base map's tile URL template (`serve --tiles`), null without one.
        '401': {$ref: '#/components/responses/Unauthorized'}
  /api/cluster:
    get:
      summary: The processes attached to the database.
      description: API servers, workers and an `all` process heard from within a minute, with their last heartbeat and the runs each holds by a claim (PostgreSQL). A SQLite database has one process, and the list is empty.
      responses:
        '200':
          description: The members, newest heartbeat first.
          content:
            application/json:
              schema:
                type: array
                items:
                  type: object
                  required: [id, role, host, pid, started_at, heartbeat_at, silent_s, claims]
                  properties:
                    id: {type: string}
                    role: {type: string, enum: [all, api, worker]}
                    host: {type: string}
                    pid: {type: integer}
                    started_at: {type: string}
                    heartbeat_at: {type: string}
                    silent_s: {type: number, description: Seconds since its last heartbeat.}
                    claims:
                      type: array
                      items: {type: integer}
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
  /api/scenarios/{name}/features.geojson:
    get:
      operationId: getScenarioFeatures
      summary: A built-in scenario as the map editor's features.
      parameters:
        - name: name
          in: path
          required: true
          schema: {type: string}
      responses:
        '200':
          description: >-
            A FeatureCollection in lon/lat by the area's projection, the roles
            the import reads (`area`, `hole`, `denied`, `prior`, `start`,
            `landing`, `target`); `name`, and `targets` when they are drawn from the
            prior map. Imported back onto the mission it gives the mission.
          content:
            application/geo+json:
              schema:
                type: object
                required: [type, features]
                properties:
                  type: {type: string, enum: [FeatureCollection]}
                  name: {type: string}
                  targets: {type: object}
                  features: {type: array, items: {type: object}}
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
      operationId: createMission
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
          links:
            GetMission:
              operationId: getMission
              parameters:
                id: '$response.body#/id'
            DeleteMission:
              operationId: deleteMission
              parameters:
                id: '$response.body#/id'
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '413': {$ref: '#/components/responses/TooLarge'}
        '422': {$ref: '#/components/responses/Unprocessable'}
  /api/missions/import:
    post:
      operationId: importMission
      summary: Import a mission from a map file and store it.
      description: >-
        The body is the file as it is: a GeoJSON FeatureCollection whose
        features carry `properties.role` (`area`, `hole`, `denied`,
        `prior`, `start`, `landing`, `target`; see the README's "Imports"). What the
        file does not say (vehicle types, sensing, comms, duration, cell)
        comes from `base`. A file that is not a valid mission is a 422 whose
        `field` names the feature (`features[3].geometry`); nothing is
        stored then. `format=plan` reads a QGroundControl plan (inclusion
        fence polygons are the area, else the first Survey item's polygon;
        exclusion polygons and circles are denied areas; the planned home
        position is the fleet's start). `format=kml` reads a KML document:
        each Placemark is a feature, its role from its ExtendedData `role`
        or the first word of its name that is a role, its other
        ExtendedData values its properties, a Polygon's inner boundaries
        holes; errors name `placemarks[i]`.
        `format=geotiff` (a GeoTIFF in EPSG:4326) and `format=ascii` (an
        Esri ASCII grid in lon/lat) are raster priors: the stored mission
        is `base` (which must be geographic) with that raster as its
        `raster` prior.
      parameters:
        - name: format
          in: query
          required: false
          description: The file's format; absent, from the content type (`application/geo+json` or `application/json` is GeoJSON, `application/vnd.google-earth.kml+xml` KML, `image/tiff` a GeoTIFF).
          schema: {type: string, enum: [geojson, plan, kml, geotiff, ascii]}
        - name: base
          in: query
          required: false
          description: A built-in scenario's name (default paper-homogeneous) or a stored mission's id.
          schema: {type: string}
      requestBody:
        required: true
        content:
          application/geo+json:
            schema: {type: object}
          application/json:
            schema: {type: object}
          image/tiff:
            schema: {type: string, format: binary}
      responses:
        '201':
          description: Stored.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Created'}
          links:
            GetImportedMission:
              operationId: getMission
              parameters:
                id: '$response.body#/id'
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '413': {$ref: '#/components/responses/TooLarge'}
        '422': {$ref: '#/components/responses/Unprocessable'}
  /api/missions/{id}/features.geojson:
    get:
      operationId: getMissionFeatures
      summary: A stored mission as the map editor's features.
      parameters:
        - $ref: '#/components/parameters/Id'
      responses:
        '200':
          description: >-
            A FeatureCollection in lon/lat by the area's projection, the roles
            the import reads (`area`, `hole`, `denied`, `prior`, `start`,
            `landing`, `target`); `name`, and `targets` when they are drawn from the
            prior map. Imported back onto the mission it gives the mission.
          content:
            application/geo+json:
              schema:
                type: object
                required: [type, features]
                properties:
                  type: {type: string, enum: [FeatureCollection]}
                  name: {type: string}
                  targets: {type: object}
                  features: {type: array, items: {type: object}}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '422': {$ref: '#/components/responses/Unprocessable'}
  /api/missions/{id}:
    get:
      operationId: getMission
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
    delete:
      operationId: deleteMission
      summary: Delete a stored mission. Refused (409) while stored runs use it, unless `cascade=true`, which deletes those runs too (each with all its steps, frames, events and inputs) in the same transaction. A cascade never deletes a queued or running run; it answers 409 naming them (cancel them first).
      parameters:
        - $ref: '#/components/parameters/Id'
        - name: cascade
          in: query
          description: Delete the mission's runs with it.
          schema: {type: boolean, default: false}
      responses:
        '204': {$ref: '#/components/responses/Deleted'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409':
          description: Runs use the mission (without `cascade`), or some of them are queued or running.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Error'}
  /api/runs:
    get:
      summary: Runs, filtered and paged.
      parameters:
        - name: mission_id
          in: query
          schema: {type: integer, minimum: 1, maximum: 9223372036854775807}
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
      operationId: createRun
      summary: Start a run. `batch` runs as fast as it can; `live` paces its steps at `dt / speed` seconds and takes commands; `live` with `world` `external` plans for vehicles that report telemetry (a step every `dt / speed` seconds or as soon as every active vehicle has reported).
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
          links:
            GetRun:
              operationId: getRun
              parameters:
                id: '$response.body#/id'
            GetRunMetrics:
              operationId: getRunMetrics
              parameters:
                id: '$response.body#/id'
            GetRunEvents:
              operationId: getRunEvents
              parameters:
                id: '$response.body#/id'
            GetRunTracks:
              operationId: getRunTracks
              parameters:
                id: '$response.body#/id'
            GetUavPlan:
              operationId: getUavPlan
              parameters:
                id: '$response.body#/id'
                uav: 1
            CommandRun:
              operationId: commandRun
              parameters:
                id: '$response.body#/id'
            CancelRun:
              operationId: cancelRun
              parameters:
                id: '$response.body#/id'
            ResumeRun:
              operationId: resumeRun
              parameters:
                id: '$response.body#/id'
            PostTelemetry:
              operationId: postTelemetry
              parameters:
                id: '$response.body#/id'
            GetRunNext:
              operationId: getRunNext
              parameters:
                id: '$response.body#/id'
            GetUavNext:
              operationId: getUavNext
              parameters:
                id: '$response.body#/id'
                uav: 1
            GetRunMission:
              operationId: getRunMission
              parameters:
                id: '$response.body#/id'
            GetRunInputs:
              operationId: getRunInputs
              parameters:
                id: '$response.body#/id'
            DeleteRun:
              operationId: deleteRun
              parameters:
                id: '$response.body#/id'
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404':
          description: The `mission_id` names no stored mission.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Error'}
        '413': {$ref: '#/components/responses/TooLarge'}
        '422': {$ref: '#/components/responses/Unprocessable'}
        '429': {$ref: '#/components/responses/Busy'}
  /api/runs/{id}:
    get:
      operationId: getRun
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
    delete:
      operationId: deleteRun
      summary: Delete an ended run with every row that belongs to it (steps, UAV steps, stream frames, events, session inputs), in one transaction. Its reads, exports and stream then answer 404; a client streaming it gets a close frame with code 4404.
      parameters:
        - $ref: '#/components/parameters/Id'
      responses:
        '204': {$ref: '#/components/responses/Deleted'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409':
          description: The run is queued or running (cancel it first).
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Error'}
  /api/runs/{id}/cancel:
    post:
      operationId: cancelRun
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
      operationId: getRunMetrics
      summary: The stored per-step series (JSON, or CSV with `format=csv` or `Accept text/csv`).
      parameters:
        - $ref: '#/components/parameters/Id'
        - name: format
          in: query
          schema: {type: string, enum: [json, csv]}
        - name: from
          in: query
          description: First step of the series (default 0).
          schema: {type: integer, minimum: 0, maximum: 4294967295}
        - name: to
          in: query
          description: One past the last step (default the run's end); a window with `to` at or before `from` is an empty series.
          schema: {type: integer, minimum: 0, maximum: 4294967295}
        - name: uavs
          in: query
          description: With every UAV's rows (default true); `false` gives the global metrics alone.
          schema: {type: boolean}
      responses:
        '200':
          description: The series.
          content:
            application/json:
              schema:
                type: object
                properties:
                  run: {type: integer}
                  series:
                    type: array
                    description: 'One record a step (time, global metrics, every UAV with its `decision_ms`); a live run''s steps also carry `late_ms`, how long after it was due the step went out.'
                    items: {type: object}
            text/csv: {}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/runs/{id}/events:
    get:
      operationId: getRunEvents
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
      operationId: resumeRun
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
        '429': {$ref: '#/components/responses/Busy'}
  /api/runs/{id}/commands:
    post:
      operationId: commandRun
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
        '413': {$ref: '#/components/responses/TooLarge'}
        '422': {$ref: '#/components/responses/Unprocessable'}
        '504':
          description: An API server (`serve --role api`) waited 10 s for the worker that runs the run to answer.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Error'}
  /api/runs/{id}/stream:
    get:
      summary: The run's frames over a WebSocket (upgrade required).
      description: |
        JSON text frames, each with a `type`: one `hello` (run, status,
        mode, current `step`, `steps_total`, `from_step`, `grid`, `origin`,
        true `targets` (none for an external session; `world` says which),
        an outlined area's `outline` (rings in local metres by polygon,
        shell first; absent for the whole rectangle), the resolved
        `mission`); then one `step` per step
        from `from_step` (the step's record: `t`, global metrics and
        `uavs`; `links` that delivered, targets `found`, `events`, denied
        `areas` where they are (to the centimetre), and `cells` — base64 of
        the global-map cells whose quantised values (`round(v * 255)`)
        changed, as runs of consecutive indices: per run a little-endian
        u32 first index and u16 length, then that many `p` bytes, then as
        many `chi` bytes; the first frame past step 0 has `"full": true`
        and every cell); external sessions also send a `plan` frame (as
        `GET /api/runs/{id}/next`) after each step; then
        `done` (`status`, `summary`). A client of an external session may
        send `telemetry` frames (a Telemetry document with `"type":
        "telemetry"`); each gets `telemetry_ack` (`uav`, `step`,
        `rejoins`) or `telemetry_error` (`status`, `reason`, `error`,
        `field`). A client that falls over 256 frames
        behind gets `lagged` (`missed`, `next_step`) and continues from
        storage. The server pings every 15 s and drops a client that has
        not answered for 45 s; client frames are limited to 64 KiB. A
        run deleted while a client streams it (only an ended run can be)
        ends the stream with a close frame of code 4404 (`run deleted`),
        without `done`: do not reconnect. With a
        token set, browsers may connect only from this server's origin or
        an allowed CORS origin.
      parameters:
        - $ref: '#/components/parameters/Id'
        - name: from_step
          in: query
          schema: {type: integer, minimum: 0, maximum: 4294967295, default: 0}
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
      operationId: getUavPlan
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
  /api/runs/{id}/mission:
    get:
      operationId: getRunMission
      summary: The resolved mission document the run runs.
      parameters:
        - $ref: '#/components/parameters/Id'
      responses:
        '200':
          description: The mission.
          content:
            application/json:
              schema: {type: object}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/runs/{id}/inputs:
    get:
      operationId: getRunInputs
      summary: 'An external session''s stored input of every step: the reports used (`uav`, `x`, `y`, `heading`, `detections` as cells) and the vehicles marked lost for silence. With the mission, the seed and the command events they re-plan the session offline to the same steps and plans. Empty for other runs.'
      parameters:
        - $ref: '#/components/parameters/Id'
      responses:
        '200':
          description: One entry per step, in step order.
          content:
            application/json:
              schema:
                type: array
                items:
                  type: object
                  required: [step, input]
                  properties:
                    step: {type: integer}
                    input:
                      type: object
                      properties:
                        lost: {type: array, items: {type: integer}}
                        reports: {type: array, items: {type: object}}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/runs/{id}/telemetry:
    post:
      operationId: postTelemetry
      summary: One vehicle's report to an external session, for the step it is taking reports for. At most one per vehicle and step is used; every refusal is counted (`GET /api/runs/{id}`, `session.telemetry`).
      parameters:
        - $ref: '#/components/parameters/Id'
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/Telemetry'}
      responses:
        '202':
          description: Taken for `step`; `rejoins` when the vehicle was lost for silence.
          content:
            application/json:
              schema:
                type: object
                properties:
                  accepted: {type: boolean}
                  uav: {type: integer}
                  step: {type: integer}
                  rejoins: {type: boolean}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409':
          description: 'Not an external session, not running, or the report is `late`, `ahead`, a `duplicate`, `out_of_order`, or for a vehicle lost by command (`lost_uav`): see `reason`.'
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Error'}
        '413': {$ref: '#/components/responses/TooLarge'}
        '422':
          description: Malformed (`invalid`), outside the area (`outside_area`) or for an unknown vehicle (`unknown_uav`); `field` names what.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Error'}
        '504':
          description: An API server (`serve --role api`) waited 10 s for the worker that runs the session to answer.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Error'}
  /api/runs/{id}/next:
    get:
      operationId: getRunNext
      summary: The latest plan of a running external session.
      parameters:
        - $ref: '#/components/parameters/Id'
        - name: after
          in: query
          description: Wait (up to 20 s) for the plan of a step after this one; the latest plan when none comes.
          schema: {type: integer, minimum: 0, maximum: 4294967295}
      responses:
        '200':
          description: The `plan` frame.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Plan'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
  /api/runs/{id}/uavs/{uav}/next:
    get:
      operationId: getUavNext
      summary: One active vehicle's next search point, planned sequence and one-item mission (command 16), from the latest plan of a running external session.
      parameters:
        - $ref: '#/components/parameters/Id'
        - name: uav
          in: path
          required: true
          schema: {type: integer, minimum: 1}
      responses:
        '200':
          description: The vehicle's entry of the plan frame, with the plan's `run`, `step` and `t`.
          content:
            application/json:
              schema:
                type: object
                required: [uav, status, next, sequence, mission_item]
                properties:
                  uav: {type: integer}
                  status: {type: string}
                  next: {type: object}
                  sequence: {type: array, items: {type: object}}
                  mission_item: {type: object}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409':
          description: Not a running external session, or the vehicle is lost (`silent` ones rejoin when they report).
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Error'}
  /api/runs/{id}/tracks:
    get:
      operationId: getRunTracks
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
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/runs/{id}/area.geojson:
    get:
      operationId: getRunArea
      summary: The run's area as flown, GeoJSON (RFC 7946, lon/lat by the area's projection).
      description: >-
        One `area` feature (the rectangle, or the boundary as a Polygon or
        MultiPolygon with its holes as inner rings; `hole_ceilings` by
        hole) and one `denied` feature per denied area where the mission
        places it at t = 0 (a circle as a 64-gon with its `radius`).
      parameters:
        - $ref: '#/components/parameters/Id'
      responses:
        '200':
          description: A FeatureCollection.
          content:
            application/geo+json:
              schema:
                type: object
                properties:
                  type: {type: string, enum: [FeatureCollection]}
                  features: {type: array, items: {type: object}}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/runs/{id}/maps/{file}:
    get:
      operationId: getRunMap
      summary: One global map of a step as a GeoTIFF.
      description: >-
        The map after step `step` (default: the last stored), replayed
        from the run's seed and its stored commands and inputs: the
        probability `p`, the uncertainty `chi`, or each cell's share of
        POS (they sum to the step's `pos`). A float32 single-band GeoTIFF
        in the mission's transverse Mercator frame (declared in its
        GeoKeys; its coordinates are the mission's local metres), pixel is
        area, the upper-left corner at (0, rows x cell); cells outside the
        area or in a hole are nodata (-9999). Replays run one at a time.
      parameters:
        - $ref: '#/components/parameters/Id'
        - name: file
          in: path
          required: true
          schema: {type: string, enum: [probability.tif, uncertainty.tif, pos.tif]}
        - name: step
          in: query
          required: false
          description: The step (0 is the prior); at most the last stored step.
          schema: {type: integer, minimum: 0, maximum: 4294967295}
      responses:
        '200':
          description: The GeoTIFF.
          content:
            image/tiff:
              schema: {type: string, format: binary}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '422': {$ref: '#/components/responses/Unprocessable'}
  /api/experiments:
    get:
      summary: Experiments, newest first, without their results.
      parameters:
        - $ref: '#/components/parameters/Limit'
        - $ref: '#/components/parameters/Offset'
      responses:
        '200':
          description: The experiments.
          content:
            application/json:
              schema:
                type: array
                items:
                  type: object
                  properties:
                    id: {type: integer}
                    status: {type: string, enum: [queued, running, done, failed, interrupted]}
                    request: {type: object}
                    runs_total: {type: integer}
                    error: {type: [string, 'null']}
                    created_at: {type: string}
                    finished_at: {type: [string, 'null']}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
    post:
      operationId: createExperiment
      summary: Start a Monte Carlo experiment over seeds and variants (the paper's Figs. 21-22).
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              description: Exactly one of `mission_id`, `mission` and `scenario`.
              oneOf:
                - required: [mission_id]
                - required: [mission]
                - required: [scenario]
              properties:
                mission_id: {type: integer, minimum: 1}
                mission: {$ref: '#/components/schemas/Mission'}
                scenario: {type: string, enum: [paper-homogeneous, paper-dynamic, sea-drift]}
                variants: {type: array, items: {type: string}, maxItems: 16}
                runs: {type: integer, minimum: 1, maximum: 100, default: 10, description: 'Runs per variant; runs x variants x steps may not exceed 270,000 (422).'}
                seed_base: {type: integer, minimum: 0}
                duration: {type: number, exclusiveMinimum: 0}
                paired:
                  type: array
                  maxItems: 16
                  description: Pairs of the experiment's variants to compare seed by seed (mean differences a - b with bootstrap intervals).
                  items:
                    type: object
                    additionalProperties: false
                    required: [a, b]
                    properties:
                      a: {type: string}
                      b: {type: string}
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
          links:
            GetExperiment:
              operationId: getExperiment
              parameters:
                id: '$response.body#/id'
            DeleteExperiment:
              operationId: deleteExperiment
              parameters:
                id: '$response.body#/id'
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404':
          description: The `mission_id` names no stored mission.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Error'}
        '413': {$ref: '#/components/responses/TooLarge'}
        '422': {$ref: '#/components/responses/Unprocessable'}
        '429': {$ref: '#/components/responses/Busy'}
  /api/experiments/{id}:
    get:
      operationId: getExperiment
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
                  runs_done: {type: integer, description: Runs finished so far.}
                  result: {type: [object, 'null']}
                  error: {type: [string, 'null']}
                  created_at: {type: string}
                  finished_at: {type: [string, 'null']}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
    delete:
      operationId: deleteExperiment
      summary: Delete an experiment that has ended, with its result.
      parameters:
        - $ref: '#/components/parameters/Id'
      responses:
        '204': {$ref: '#/components/responses/Deleted'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409':
          description: The experiment is queued or running.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Error'}
  /api/experiments/{id}/plot.svg:
    get:
      summary: One of a finished experiment's plots as SVG (mean curves with 95% bands, or per-variant means with bootstrap intervals).
      parameters:
        - $ref: '#/components/parameters/Id'
        - name: metric
          in: query
          schema:
            type: string
            enum: [uncertainty, residual_probability, targets_found, pos, time_all_found, pos_auc, uncertainty_auc, targets_found_final]
            default: uncertainty
      responses:
        '200':
          description: The plot.
          content:
            image/svg+xml:
              schema: {type: string}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409':
          description: The experiment is not done yet (or was stored by an older version).
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Error'}
