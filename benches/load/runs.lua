-- wrk script: each connection alternates POST /api/runs (a 10-step batch
-- run of paper-homogeneous) and GET /api/runs/{id} of the run it created.
--   wrk -t2 -c16 -d20s -s benches/load/runs.lua http://127.0.0.1:8080
local last = nil
local posting = true
local counts = {}

request = function()
  if posting or last == nil then
    posting = false
    return wrk.format("POST", "/api/runs", {["Content-Type"] = "application/json"},
      '{"scenario": "paper-homogeneous", "duration": 10}')
  end
  posting = true
  return wrk.format("GET", "/api/runs/" .. last)
end

response = function(status, headers, body)
  local id = body:match('^{"id":(%d+),"status":"queued"}')
  if id then last = id end
end
