openapi: 3.1.0
info:
  title: uavsearch
  version: 0.1.0
  description: |
    Cooperative search by heterogeneous UAV fleets. Errors are JSON
    `{"error": "...", "field": "..."}`. With `--token`, every `/api` route
    needs `Authorization: Bearer <token>`.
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
      summary: Start a run (batch; live runs are not available in this version).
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
  /api/runs/{id}/tracks:
    get:
      summary: Every UAV's flown track as GeoJSON (RFC 7946, lon/lat from the mission's origin; 0° N 0° E when it has none).
      parameters:
        - $ref: '#/components/parameters/Id'
      responses:
        '200':
          description: A FeatureCollection with one LineString per UAV.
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
