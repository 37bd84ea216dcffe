"""The task layer: reference commands, buoyancy events, scenarios, observation and reward."""
