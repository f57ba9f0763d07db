#include "envs/pusht/pusht_sim.h"

#include <box2d/box2d.h>

#include "hcp/core/error.h"

namespace hcp::envs::pusht {
namespace {

constexpr double kPixelsPerUnit = 20.0;
// Box2D's solver iterations per step (its recommended defaults).
constexpr int kVelocityIterations = 8;
constexpr int kPositionIterations = 3;

b2Vec2 to_units(Point2 p) {
  return b2Vec2(static_cast<float>(p.x / kPixelsPerUnit), static_cast<float>(p.y / kPixelsPerUnit));
}
Point2 to_pixels(const b2Vec2& v) { return {v.x * kPixelsPerUnit, v.y * kPixelsPerUnit}; }

void add_wall(b2World& world, Point2 a, Point2 b) {
  // A segment of radius r is a box of half-thickness r around it (Box2D's edges have none).
  b2BodyDef def;
  def.type = b2_staticBody;
  def.position = to_units({(a.x + b.x) / 2, (a.y + b.y) / 2});
  b2Body* body = world.CreateBody(&def);
  const double half_x = (std::abs(b.x - a.x) / 2 + kWallRadius) / kPixelsPerUnit;
  const double half_y = (std::abs(b.y - a.y) / 2 + kWallRadius) / kPixelsPerUnit;
  b2PolygonShape box;
  box.SetAsBox(static_cast<float>(half_x), static_cast<float>(half_y));
  b2FixtureDef fixture;
  fixture.shape = &box;
  fixture.friction = 0.0f;
  body->CreateFixture(&fixture);
}

}  // namespace

PushTSim::PushTSim(const PushTSettings& settings) : settings_(settings) {
  if (settings.sim_hz % settings.control_hz != 0) {
    throw ConfigError("env.pusht: sim_hz (" + std::to_string(settings.sim_hz) +
                      ") must be a multiple of control_hz (" +
                      std::to_string(settings.control_hz) + ")");
  }
  substeps_ = settings.sim_hz / settings.control_hz;
  set_state({{256, 400}, {0, 0}, {256, 300, 0}});
}

PushTSim::~PushTSim() = default;

void PushTSim::set_state(const SimState& state) {
  world_ = std::make_unique<b2World>(b2Vec2(0.0f, 0.0f));
  world_->SetAllowSleeping(false);
  world_->SetWarmStarting(true);
  world_->SetContinuousPhysics(true);

  add_wall(*world_, {kWallLow, kWallHigh}, {kWallLow, kWallLow});
  add_wall(*world_, {kWallLow, kWallLow}, {kWallHigh, kWallLow});
  add_wall(*world_, {kWallHigh, kWallLow}, {kWallHigh, kWallHigh});
  add_wall(*world_, {kWallLow, kWallHigh}, {kWallHigh, kWallHigh});

  b2BodyDef agent_def;
  agent_def.type = b2_kinematicBody;
  agent_def.position = to_units(state.agent);
  agent_def.linearVelocity = to_units(state.agent_velocity);
  agent_def.bullet = true;
  agent_ = world_->CreateBody(&agent_def);
  b2CircleShape circle;
  circle.m_radius = static_cast<float>(kAgentRadius / kPixelsPerUnit);
  b2FixtureDef agent_fixture;
  agent_fixture.shape = &circle;
  agent_fixture.friction = 0.0f;
  agent_->CreateFixture(&agent_fixture);

  b2BodyDef block_def;
  block_def.type = b2_dynamicBody;
  block_def.position = to_units({state.block.x, state.block.y});
  block_def.angle = static_cast<float>(state.block.angle);
  block_def.fixedRotation = false;
  block_ = world_->CreateBody(&block_def);
  for (const Polygon& part : tee_parts_local()) {
    b2Vec2 vertices[4];
    for (int i = 0; i < 4; ++i) vertices[i] = to_units(part[static_cast<size_t>(i)]);
    b2PolygonShape shape;
    shape.Set(vertices, 4);
    b2FixtureDef fixture;
    fixture.shape = &shape;
    fixture.density = 1.0f;  // replaced by the mass data below
    fixture.friction = 0.0f;
    fixture.restitution = 0.0f;
    block_->CreateFixture(&fixture);
  }
  // DP's mass, centre of mass and inertia. Box2D's I is about the body origin.
  b2MassData mass;
  mass.mass = 1.0f;
  mass.center = to_units(tee_centre_of_mass());
  const double units2 = kPixelsPerUnit * kPixelsPerUnit;
  mass.I = static_cast<float>(tee_inertia() / units2 + b2Dot(mass.center, mass.center));
  block_->SetMassData(&mass);
}

SimState PushTSim::state() const {
  SimState s;
  s.agent = to_pixels(agent_->GetPosition());
  s.agent_velocity = to_pixels(agent_->GetLinearVelocity());
  const b2Vec2 origin = block_->GetPosition();
  s.block = {origin.x * kPixelsPerUnit, origin.y * kPixelsPerUnit, block_->GetAngle()};
  return s;
}

void PushTSim::physics_step(Point2 target) {
  const double dt = 1.0 / settings_.sim_hz;
  const Point2 p = to_pixels(agent_->GetPosition());
  const Point2 v = to_pixels(agent_->GetLinearVelocity());
  const Point2 accel{settings_.k_p * (target.x - p.x) - settings_.k_v * v.x,
                     settings_.k_p * (target.y - p.y) - settings_.k_v * v.y};
  agent_->SetLinearVelocity(to_units({v.x + accel.x * dt, v.y + accel.y * dt}));
  block_->SetLinearVelocity(b2Vec2(0.0f, 0.0f));
  block_->SetAngularVelocity(0.0f);
  world_->Step(static_cast<float>(dt), kVelocityIterations, kPositionIterations);
}

void PushTSim::control_step(Point2 target) {
  for (int i = 0; i < substeps_; ++i) physics_step(target);
}

bool PushTSim::agent_touches_block() const {
  for (const b2ContactEdge* edge = agent_->GetContactList(); edge != nullptr; edge = edge->next) {
    if (edge->other == block_ && edge->contact->IsTouching()) return true;
  }
  return false;
}

}  // namespace hcp::envs::pusht
