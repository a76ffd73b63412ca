// A 1000-box pile settling in a bin, one world step per iteration, for each method at equal
// dt, plus Bullet at the step size it is usually run with; 64 compounds in a bin, volume and
// Bullet. Counters: the force stage's share of
// the step (it runs every overlap kernel), contacts, and the critical time step the volume
// model reports.
#include <bullet_ext/world.h>

#include <benchmark/benchmark.h>
#include <btBulletDynamicsCommon.h>

#include <chrono>
#include <cmath>
#include <ctime>
#include <cstdio>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

namespace {

using namespace bullet_ext;

// A world with a floor and a square bin of four walls (inner half width `half`, walls of half
// length `length` and half height `height`), bodies added by add(), and finish(): friction
// and restitution on every body, volume or penetration contact installed (none for Bullet),
// then 0.05 s of settling before timing. The shapes are the Bin's (own), so that they outlive
// the contact world, whose uninstall gives every body's AABB again.
struct Bin {
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btDiscreteDynamicsWorld world{&dispatcher, &broadphase, &solver, &config};
  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  std::vector<std::unique_ptr<btDefaultMotionState>> states;
  std::vector<std::unique_ptr<btRigidBody>> bodies;
  std::unique_ptr<ContactWorld> contact;

  Bin(double half, double length, double height) {
    world.setGravity(btVector3(0, 0, -9.81));
    auto* wallX = own<btBoxShape>(btVector3(0.1, length, height));
    auto* wallY = own<btBoxShape>(btVector3(length, 0.1, height));
    add(own<btStaticPlaneShape>(btVector3(0, 0, 1), 0.0), 0, btVector3(0, 0, 0));
    add(wallX, 0, btVector3(-half - 0.1, 0, height));
    add(wallX, 0, btVector3(half + 0.1, 0, height));
    add(wallY, 0, btVector3(0, -half - 0.1, height));
    add(wallY, 0, btVector3(0, half + 0.1, height));
  }

  template <class Shape, class... Args>
  Shape* own(Args&&... args) {
    shapes.push_back(std::make_unique<Shape>(std::forward<Args>(args)...));
    return static_cast<Shape*>(shapes.back().get());
  }

  btRigidBody* add(btCollisionShape* s, double mass, const btVector3& p,
                   const btQuaternion& q = btQuaternion::getIdentity()) {
    btVector3 inertia(0, 0, 0);
    if (mass > 0) s->calculateLocalInertia(mass, inertia);
    states.push_back(std::make_unique<btDefaultMotionState>(btTransform(q, p)));
    bodies.push_back(std::make_unique<btRigidBody>(btRigidBody::btRigidBodyConstructionInfo(mass, states.back().get(), s, inertia)));
    world.addRigidBody(bodies.back().get());
    return bodies.back().get();
  }

  void finish(ContactMethod* method, double dt) {
    for (auto& b : bodies) b->setFriction(0.5), b->setRestitution(0.3);
    if (method) {
      WorldContactDef def = defaultWorldContactDef();
      def.method = *method;
      def.potential = powerPotential(6.1e9, 2.0);
      def.penetrationKn = 2.5e6;  // four points of a face: 1e7 N/m, the volume model's face stiffness
      def.restitution = 0.3;
      def.friction = 0.5;
      contact = install(world, def);
    }
    for (int i = 0; i < static_cast<int>(0.05 / dt); ++i) world.stepSimulation(dt, 0, dt);
  }
};

struct Pile : Bin {
  Pile(ContactMethod* method, double dt) : Bin(1.0 + 0.2, 1.5, 2.0) {
    btCollisionShape* box = own<btBoxShape>(btVector3(0.1, 0.1, 0.1));
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> jitter(-1e-3, 1e-3);
    for (int i = 0; i < 10; ++i)
      for (int j = 0; j < 10; ++j)
        for (int k = 0; k < 10; ++k)
          add(box, 1.0, btVector3(-0.99 + 0.22 * i + jitter(rng), -0.99 + 0.22 * j + jitter(rng), 0.101 + 0.202 * k));
    finish(method, dt);
  }
};

// One world step per iteration of a Scene (Pile, CompoundPile); counters as above.
template <class Scene>
void run(benchmark::State& state, ContactMethod* method, double dt) {
  Scene scene(method, dt);
  double stage = 0;
  long contacts = 0, steps = 0;
  double critical = 1e300;
  for (auto _ : state) {
    scene.world.stepSimulation(dt, 0, dt);
    if (scene.contact) {
      const EnergyLedger L = scene.contact->ledger();
      stage += L.stageSeconds;
      contacts += L.contacts;
      if (L.criticalTimeStep > 0) critical = std::min(critical, L.criticalTimeStep);
    } else {
      contacts += scene.dispatcher.getNumManifolds();
    }
    ++steps;
  }
  state.counters["dt"] = dt;
  state.counters["contacts"] = static_cast<double>(contacts) / static_cast<double>(steps);
  if (scene.contact) {
    state.counters["stage_seconds_per_step"] = stage / static_cast<double>(steps);
    if (critical < 1e300) state.counters["critical_dt"] = critical;
  }
}

ContactMethod kVolume = ContactMethod::Volume;
ContactMethod kPenetration = ContactMethod::Penetration;

void BM_Pile1000_volume(benchmark::State& s) { run<Pile>(s, &kVolume, 1e-4); }
void BM_Pile1000_penetration(benchmark::State& s) { run<Pile>(s, &kPenetration, 1e-4); }
void BM_Pile1000_bullet(benchmark::State& s) { run<Pile>(s, nullptr, 1e-4); }
void BM_Pile1000_bullet_dt240(benchmark::State& s) { run<Pile>(s, nullptr, 1.0 / 240); }

BENCHMARK(BM_Pile1000_volume)->Name("BM_Pile1000/volume")->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_Pile1000_penetration)->Name("BM_Pile1000/penetration")->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_Pile1000_bullet)->Name("BM_Pile1000/bullet")->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_Pile1000_bullet_dt240)->Name("BM_Pile1000/bullet_dt240")->Unit(benchmark::kMillisecond)->MinTime(2.0);

// 64 compounds in the same bin, each an L of three boxes (half side 0.05) with a cylinder
// child (radius 0.05, half length 0.05, tessellated) on its short leg, dropped in a 4 × 4 × 4
// grid so that they settle onto the floor and onto each other: compound pairs, compounds
// against the floor and the walls. One step per iteration after 0.05 s of settling.
struct CompoundPile : Bin {
  CompoundPile(ContactMethod* method, double dt) : Bin(0.5, 0.6, 1.0) {
    auto* cube = own<btBoxShape>(btVector3(0.05, 0.05, 0.05));
    auto* drum = own<btCylinderShapeZ>(btVector3(0.05, 0.05, 0.05));
    auto* piece = own<btCompoundShape>();
    const btQuaternion I = btQuaternion::getIdentity();
    piece->addChildShape(btTransform(I, btVector3(-0.05, -0.05, 0)), cube);
    piece->addChildShape(btTransform(I, btVector3(0.05, -0.05, 0)), cube);
    piece->addChildShape(btTransform(I, btVector3(-0.05, 0.05, 0)), cube);
    piece->addChildShape(btTransform(I, btVector3(-0.05, 0.15, 0)), drum);
    std::mt19937 rng(2);
    std::uniform_real_distribution<double> angle(0, 2 * M_PI);
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j)
        for (int k = 0; k < 4; ++k)
          add(piece, 1.0, btVector3(-0.36 + 0.24 * i, -0.36 + 0.24 * j, 0.06 + 0.12 * k),
              btQuaternion(btVector3(0, 0, 1), angle(rng)));
    finish(method, dt);
  }
};

void BM_Compounds64_volume(benchmark::State& s) { run<CompoundPile>(s, &kVolume, 1e-4); }
void BM_Compounds64_bullet(benchmark::State& s) { run<CompoundPile>(s, nullptr, 1e-4); }

BENCHMARK(BM_Compounds64_volume)->Name("BM_Compounds64/volume")->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_Compounds64_bullet)->Name("BM_Compounds64/bullet")->Unit(benchmark::kMillisecond)->MinTime(2.0);

// --dt_sweep: each method for 1 s of simulated time at several steps; a pile is stable at a dt
// when no box leaves the bin and the kinetic energy at the end is below 1 J (1000 boxes of
// 1 kg settling from 2 cm drops).
int dtSweep(const std::string& only) {
  struct Case {
    const char* name;
    ContactMethod* method;
    double dt;
  };
  const Case cases[] = {{"volume", &kVolume, 1e-4},          {"volume", &kVolume, 2e-4},
                        {"volume", &kVolume, 4e-4},          {"penetration", &kPenetration, 1e-4},
                        {"penetration", &kPenetration, 2e-4}, {"penetration", &kPenetration, 4e-4},
                        {"bullet", nullptr, 1.0 / 240},       {"bullet", nullptr, 1.0 / 60}};
  std::printf("| method | dt (s) | kinetic at 1 s (J) | highest box (m) | stable | CPU s per simulated s |\n");
  std::printf("| --- | --- | --- | --- | --- | --- |\n");
  for (const Case& c : cases) {
    if (!only.empty() && only != c.name) continue;
    Pile pile(c.method, c.dt);
    // Processor time, not wall time: the sweep is long and the machine may be shared (run it
    // with OMP_NUM_THREADS=1 so that one thread's time is the cost).
    const std::clock_t start = std::clock();
    const int steps = static_cast<int>(0.95 / c.dt);  // the pile already ran 0.05 s
    for (int i = 0; i < steps; ++i) pile.world.stepSimulation(c.dt, 0, c.dt);
    const double cpu = static_cast<double>(std::clock() - start) / CLOCKS_PER_SEC;
    double K = 0, top = 0;
    bool finite = true;
    for (auto& b : pile.bodies) {
      if (b->getInvMass() == 0) continue;
      const btVector3 v = b->getLinearVelocity(), w = b->getAngularVelocity();
      K += 0.5 * v.length2() / b->getInvMass() + 0.5 * w.dot(b->getLocalInertia() * w);
      top = std::max(top, static_cast<double>(b->getWorldTransform().getOrigin().z()));
      finite = finite && std::isfinite(v.x()) && std::isfinite(w.x());
    }
    const bool stable = finite && K < 1.0 && top < 2.5;
    std::printf("| %s | %.3g | %.3g | %.3g | %s | %.3g |\n", c.name, c.dt, K, top, stable ? "yes" : "no",
                cpu / 0.95);
    std::fflush(stdout);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i)
    if (std::string(argv[i]).rfind("--dt_sweep", 0) == 0) {
      const std::string a = argv[i];
      return dtSweep(a.size() > 11 ? a.substr(11) : std::string());  // --dt_sweep[=method]
    }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
